// Approximate nearest neighbours for large sets of binary descriptors:
// bit-sampling LSH for the Hamming distance with multi-probe.
//
// Each of `tables` hash tables keys a descriptor by `key_bits` bit positions
// drawn at random (seeded) from the descriptor. A query probes, in every
// table, its own bucket and every bucket whose key differs in at most
// `probe_radius` bits (1 + b, or 1 + b + b(b-1)/2 buckets for b key bits),
// collects the distinct train rows found, and ranks them by exact Hamming
// distance with the brute-force tie rule (distance, train index).
//
// Trade-off. A true neighbour at Hamming distance d of n-bit descriptors is
// found by one table with probability about P(at most probe_radius of the b
// sampled bits differ), with a per-bit difference probability p = d / n, and
// by the index with 1 - (1 - that)^tables. More tables or a larger probe
// radius raise recall and cost (more probes, more candidates, memory
// 4 * (2^key_bits + rows) bytes per table); more key bits give smaller
// buckets (faster, fewer candidates) but lower recall per probe. With the
// defaults (8 tables, 16 bits, radius 1) a neighbour with 16 of 256 bits
// flipped is found with probability > 0.99 (see lsh_test). Brute force
// (matcher.h) is faster than LSH for train sets below roughly 10^4 rows.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// Parameters of HammingLsh (checked by Build()).
struct HammingLshOptions {
  int tables = 8;        // hash tables, 1..64
  int key_bits = 16;     // sampled bits per table key, 1..20 and <= descriptor bits
  int probe_radius = 1;  // multi-probe radius in key bits, 0..2
  uint64_t seed = 1;     // bit positions are drawn from this seed
};

// Counters of the last Knn() call.
struct LshQueryStats {
  int64_t probes = 0;      // buckets visited, all queries and tables
  int64_t candidates = 0;  // distinct train rows ranked, summed over queries
};

class HammingLsh {
 public:
  explicit HammingLsh(HammingLshOptions options = {});

  // Indexes a copy of `train` (CV_8UC1, continuous, 1..kMaxHammingBytes
  // bytes per row, at most kMaxDescriptorRows rows; may be empty).
  // std::invalid_argument on bad options or input.
  void Build(const cv::Mat& train);

  // Up to k approximate nearest train rows of each query row, ascending by
  // (distance, train index); fewer when fewer candidates were found. out
  // gets query.rows vectors. query must have the train's columns (or be
  // empty). threads: 0 = all hardware threads. Results do not depend on the
  // thread count. `stats` (optional) receives probe and candidate counts.
  void Knn(const cv::Mat& query, int k, int threads, std::vector<std::vector<cv::DMatch>>* out,
           LshQueryStats* stats = nullptr) const;

  const HammingLshOptions& options() const { return options_; }
  int rows() const { return rows_; }    // indexed train rows
  int bytes() const { return bytes_; }  // bytes per descriptor (0 before Build)

 private:
  uint32_t Key(const uint64_t* row, int table) const;

  HammingLshOptions options_;
  int rows_ = 0;
  int bytes_ = 0;
  int words_ = 0;
  std::vector<uint64_t> data_;                   // row-major words, zero-padded
  std::vector<std::vector<int>> bits_;           // per table: sampled bit positions
  std::vector<std::vector<uint32_t>> offsets_;   // per table: 2^key_bits + 1 bucket starts
  std::vector<std::vector<uint32_t>> items_;     // per table: row ids, by bucket
};

}  // namespace lowvis
