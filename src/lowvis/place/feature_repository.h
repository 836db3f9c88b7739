// The global feature repository of Hartmann et al. (ECMR 2013; the design of
// uzliti_slam's place recogniser, ../shared/docs/SLAM_VPR.md §1.1): every
// binary descriptor seen so far, indexed by bit-sampling LSH, each with the
// list of places it was seen in.
//  - Query: each query descriptor's nearest repository entry (LSH candidates
//    ranked by exact Hamming distance) is a match when its distance is below
//    `max_distance`; every match adds one vote to every place linked to the
//    entry. Candidates are the places with at least `min_votes` votes, by
//    votes (descending; ties: lower place id first).
//  - Insert (merge on insert): a query descriptor that matched an entry links
//    the place to that entry, so a feature seen again is one entry with two
//    places; an unmatched one becomes a new entry. Matching runs against the
//    repository as it was before the call, so two descriptors of one image
//    never merge with each other.
//  - Near-empty descriptors (at most `min_set_bits_per_byte` set bits per
//    byte on average, e.g. from flat patches) are neither indexed nor voted.
// The index grows with every insert (no rebuild).
//
// Thread contract: Query and Votes are const and reentrant; Insert and
// QueryAndInsert must not run concurrently with anything else.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

struct FeatureRepositoryOptions {
  int tables = 12;               // LSH tables, 1..64
  int key_bits = 20;             // sampled bits per key, 1..32 and <= descriptor bits
  int probe_radius = 0;          // multi-probe radius in key bits, 0..2
  int max_distance = 40;         // a match needs Hamming distance < max_distance
  int min_votes = 10;            // a candidate place needs >= min_votes votes
  int min_set_bits_per_byte = 3; // skip descriptors with popcount <= this * bytes (0 = keep all)
  uint64_t seed = 1;             // LSH bit positions are drawn from this seed
};

struct PlaceVote {
  uint32_t place = 0;
  int votes = 0;
};

struct RepositoryUpdate {
  int matched = 0;  // descriptors merged into existing entries
  int added = 0;    // new entries
  int skipped = 0;  // near-empty descriptors
};

class FeatureRepository {
 public:
  // std::invalid_argument on bad options.
  explicit FeatureRepository(FeatureRepositoryOptions options = {});

  // Candidate places for a set of descriptors (CV_8UC1 rows; every call uses
  // the width of the first insert). At most max_results (< 0: all).
  std::vector<PlaceVote> Query(const cv::Mat& descriptors, int max_results = -1) const;
  // The raw votes of every place id < num_places (no min_votes threshold).
  std::vector<int> Votes(const cv::Mat& descriptors, size_t num_places) const;
  // Adds the descriptors seen in `place` (merge on insert).
  RepositoryUpdate Insert(uint32_t place, const cv::Mat& descriptors);
  // Query, then Insert with the same matches (one search per descriptor).
  std::vector<PlaceVote> QueryAndInsert(uint32_t place, const cv::Mat& descriptors, int max_results,
                                        RepositoryUpdate* update = nullptr);

  size_t size() const { return links_.size(); }  // entries
  int DescriptorBytes() const { return bytes_; }
  // The places entry `entry` was seen in, in insertion order.
  const std::vector<uint32_t>& Links(size_t entry) const;
  const FeatureRepositoryOptions& options() const { return options_; }

 private:
  // Nearest entry of each row (-1: none within max_distance or skipped as
  // near-empty, -2: skipped).
  std::vector<int64_t> NearestEntries(const cv::Mat& descriptors) const;
  std::vector<PlaceVote> Rank(const std::vector<int64_t>& nearest, int max_results) const;
  void CheckDescriptors(const cv::Mat& d, bool inserting);
  void CheckQuery(const cv::Mat& d) const;
  uint32_t Key(const uint64_t* row, int table) const;
  bool NearEmpty(const uint64_t* row) const;

  FeatureRepositoryOptions options_;
  int bytes_ = 0, words_ = 0;
  std::vector<uint64_t> data_;                  // entries, words_ words each
  std::vector<std::vector<uint32_t>> links_;    // entry -> places
  std::vector<std::vector<int>> bits_;          // per table: sampled bit positions
  std::vector<std::unordered_map<uint32_t, std::vector<uint32_t>>> buckets_;  // per table: key -> entries
};

}  // namespace lowvis
