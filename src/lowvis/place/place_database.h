// A persistent database of places described by a dense global descriptor
// (global_descriptor.h), kept by a robot between runs.
//
// File layout (little-endian): a header, magic "LVPLACE1", version, the
// descriptor's dimensions, similarity kind and name, and an FNV-1a 64-bit
// checksum of the header; then one record per place, appended in order:
// "REC1", label length, dimensions, the label (e.g. the image path), the
// descriptor as float32, and an FNV-1a checksum of the record.
//
// Crash safety: Create writes the header to a temporary file and renames it
// over the target; Add appends one record with a single write and fsyncs it
// before returning, so an added place survives a crash. A run interrupted in
// the middle of an Add leaves at most one incomplete record at the end of
// the file: Open keeps every complete record before it, reports the torn
// tail (torn_tail_bytes) and the next Add truncates it before appending. A
// bad record that is followed by more data, a bad header, or a record of
// other dimensions is corruption: IoError naming the path and the offset.
//
// Thread contract: Query is const and reentrant; Add must not run
// concurrently with anything else on the same database or file.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/place/global_descriptor.h"

namespace lowvis {

struct PlaceMatch {
  int index = 0;  // place index in the database (insertion order)
  double score = 0;
};

class PlaceDatabase {
 public:
  // A new, empty database file for `descriptor_name` (a GlobalDescriptor of
  // `dims` dimensions). An existing file is an IoError unless `overwrite`.
  static PlaceDatabase Create(const std::string& path, const std::string& descriptor_name, int dims,
                              GlobalSimilarity similarity, bool overwrite = false);
  // Reads a database (see the crash-safety rules above).
  static PlaceDatabase Open(const std::string& path);

  // Appends one place durably (fsync). `descriptor` is one CV_32F row of
  // Dimensions() values; the label must not contain '\0' and has at most
  // 4096 bytes.
  void Add(const std::string& label, const cv::Mat& descriptor);

  // The `top` most similar places (descending score; ties: lower index).
  std::vector<PlaceMatch> Query(const cv::Mat& descriptor, int top) const;

  const std::string& path() const { return path_; }
  const std::string& descriptor_name() const { return descriptor_name_; }
  int Dimensions() const { return dims_; }
  GlobalSimilarity Similarity() const { return similarity_; }
  size_t size() const { return labels_.size(); }
  const std::string& label(size_t i) const { return labels_.at(i); }
  const cv::Mat& descriptors() const { return descriptors_; }  // size() rows
  // Bytes of an incomplete last record found by Open (0 if none).
  uint64_t torn_tail_bytes() const { return torn_tail_bytes_; }

 private:
  std::string path_;
  std::string descriptor_name_;
  int dims_ = 0;
  GlobalSimilarity similarity_ = GlobalSimilarity::kCosine;
  std::vector<std::string> labels_;
  cv::Mat descriptors_;
  uint64_t valid_bytes_ = 0;  // header + complete records
  uint64_t torn_tail_bytes_ = 0;
};

}  // namespace lowvis
