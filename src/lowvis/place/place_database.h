// A persistent database of places described by a dense global descriptor
// (global_descriptor.h), kept by a robot between runs.
//
// File layout, format version 2 (little-endian), in 4096-byte blocks:
//   block 0 [0, 4096): the header: magic "LVPLACE1", u32 version (2), u32
//     descriptor dimensions, u32 similarity kind, u32 name length, the
//     descriptor's name, an FNV-1a 64-bit checksum of those bytes, zeros.
//     Written once, by Create or by the upgrade; never rewritten in place.
//   blocks 1 and 2 [4096, 8192), [8192, 12288): commit slots 0 and 1, each
//     "LVCM", u32 slot index, u64 sequence number, u64 record count, u64
//     committed end (the offset just past the last committed record), an
//     FNV-1a checksum of those 36 bytes, zeros. A slot is valid when its
//     magic, index (sequence mod 2) and checksum are right; the valid slot of
//     the higher sequence is the last commit.
//   from 12288: one record per place, in insertion order: "REC1", u32 label
//     length, u32 dimensions, the label (e.g. the image path), the descriptor
//     as float32, and an FNV-1a checksum of the record.
//
// Crash safety. Create writes the header and two valid slots (sequence 0 and
// 1, no records) to PATH.tmp, fsyncs it, renames it over PATH and fsyncs the
// directory. Add (1) removes the bytes past the end of the records it knows
// (never part of a commit, so never reported as added), (2) writes the new
// record there and fdatasyncs it, (3) writes the commit {sequence + 1, count
// + 1, new end} into the other slot, the one not holding the last commit,
// and fdatasyncs it, and only then returns. A place reported as added is
// therefore covered by a commit on disk, and Add never overwrites or
// truncates a committed record or the last commit.
//
// Open trusts the commit, not the damage: every record inside the committed
// range must be whole, of the database's dimensions and match its checksum,
// and exactly `count` of them must end at the committed end. Otherwise, and
// for a file shorter than the committed end, a bad header, two bad slots or
// two valid slots that disagree (sequences not consecutive, the newer one
// shorter), Open throws an IoError naming the path (and the record's index
// and byte offset), and nothing is changed. Past the committed end, complete
// records with valid checksums are kept (an Add stopped after step 2:
// written, not yet committed) and the rest is a torn tail (an Add stopped in
// step 2): both are reported in warnings(), the tail in torn_tail_bytes(),
// and the next Add commits the kept records and removes the tail.
//
// Torn commit writes. A commit rewrites only the slot that does not hold the
// last commit, and each slot has its own block, so a write torn or garbled by
// a crash (even a whole block lost) leaves the header and the last commit
// intact: the damaged slot fails its checksum and the previous commit wins;
// it covers every record but the one being committed, which is complete on
// disk since step 2 and is kept as above. For the same reason one damaged
// byte anywhere in the file either leaves every place readable, unchanged,
// or makes Open throw; it never drops a committed place.
//
// Format version 1 (older files): the header (the fields above without the
// zero padding) followed directly by the records, with no commit slots. Open
// reads it as before, taking an incomplete or bad last record for an
// interrupted add, and warns that this format cannot tell an interrupted add
// from damage. The first Add upgrades the file to version 2: the records are
// written to PATH.upgrade, fsynced and renamed over PATH (then the directory
// is fsynced), under the lock, which moves to the new file. If Open dropped a
// torn tail, the old file is first kept as PATH.v1-backup, so no byte of it
// is lost.
//
// Locking. A database that adds holds an exclusive flock on its file, taken
// by Create, by Open(path, Access::kAppend) or by the first Add, until it is
// destroyed. A second writer, in this or another process, gets an IoError
// naming the path ("locked by another process") instead of waiting, so two
// writers never interleave records. Before its first write an Add checks
// that the file is still the one it read (same file, size and commit slots),
// else IoError. Readers take no lock and see the last commit (plus, while an
// add is in progress, its record as a torn tail or a kept place).
//
// Thread contract: Query is const and reentrant; Add must not run
// concurrently with anything else on the same object.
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
  // kRead takes no lock (the first Add takes it); kAppend locks the file
  // before reading it and fails at once if another writer holds it.
  enum class Access { kRead, kAppend };

  // The current format version, written by Create and by the upgrade.
  static constexpr int kFormatVersion = 2;

  // An empty database; Add and Query need one made by Create or Open.
  // Movable, not copyable (it may hold the file's lock, released when it is
  // destroyed).
  PlaceDatabase() = default;

  // A new, empty database file for `descriptor_name` (a GlobalDescriptor of
  // `dims` dimensions), locked for adding. An existing file is an IoError
  // unless `overwrite`.
  static PlaceDatabase Create(const std::string& path,
                              const std::string& descriptor_name,
                              int dims,
                              GlobalSimilarity similarity,
                              bool overwrite = false);
  // Reads a database (see the crash-safety rules above). IoError naming the
  // path for a missing, corrupt or (with kAppend) locked file.
  static PlaceDatabase Open(const std::string& path, Access access = Access::kRead);

  // Appends one place durably and commits it (see above). `descriptor` is
  // one CV_32F row of Dimensions() values; the label must not contain '\0'
  // and has at most 4096 bytes. IoError if the file is locked by another
  // writer, changed since it was read, or a write fails; after a failed
  // write every later Add throws until the database is opened again.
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
  // The file's format version: 1 until the first Add upgrades it, else 2.
  int format_version() const { return version_; }
  // Bytes past the last complete record found by Open (0 if none); the next
  // Add removes them.
  uint64_t torn_tail_bytes() const { return torn_tail_bytes_; }
  // What Open found and tolerated (old format, a torn tail, places kept past
  // the last commit, a damaged commit slot) and what Add did about it (the
  // upgrade), one sentence each, without the path.
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  // An owned file descriptor, closed (and so unlocked) on destruction.
  class Fd {
   public:
    Fd() = default;
    explicit Fd(int fd) : fd_(fd) {}
    Fd(Fd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
    Fd& operator=(Fd&& other) noexcept {
      if (this != &other) Reset(std::exchange(other.fd_, -1));
      return *this;
    }
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() { Reset(); }
    int get() const { return fd_; }
    void Reset(int fd = -1) noexcept;

   private:
    int fd_ = -1;
  };

  void Lock();     // takes the flock and checks the file is the one read
  void Upgrade();  // version 1 to 2, under the lock

  std::string path_;
  std::string descriptor_name_;
  int dims_ = 0;
  GlobalSimilarity similarity_ = GlobalSimilarity::kCosine;
  int version_ = kFormatVersion;
  std::vector<std::string> labels_;
  cv::Mat descriptors_;
  uint64_t end_ = 0;                 // just past the last complete record kept
  uint64_t file_size_ = 0;           // the file's size as read or written
  uint64_t sequence_ = 0;            // of the last commit (version 2)
  std::vector<uint8_t> slots_;       // both slots' bytes as read, to detect changes
  uint64_t device_ = 0, inode_ = 0;  // the file read, to detect a replacement
  uint64_t torn_tail_bytes_ = 0;
  std::vector<std::string> warnings_;
  Fd fd_;                // the locked file; none before the lock is taken
  bool broken_ = false;  // a write failed: the file's state is unknown
};

}  // namespace lowvis
