// Loop-closure candidates (Hartmann et al., ECMR 2013): the global feature
// repository (lowvis_place's FeatureRepository) holds every binary descriptor
// of every node; a new node's descriptors vote for the nodes they were seen
// in, and the nodes with enough votes are candidates, except the nodes of
// the odometry window (created less than `exclude_recent_s` before the new
// node), which the front end already links. Float descriptors (SIFT) have
// no repository: they get no appearance candidates (Enabled() is false).
//
// Thread contract: not reentrant (QueryAndInsert changes the repository).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "lowvis/place/feature_repository.h"

namespace lowvis::slam {

struct LoopDetectorOptions {
  // SLAM_VPR.md §1.1 (uzliti_slam's defaults): 12 tables, 20-bit keys,
  // Hamming < 40, >= 10 votes.
  FeatureRepositoryOptions repository;
  int max_candidates = 5;         // best-voted candidates returned (>= 0)
  double exclude_recent_s = 0.5;  // nodes this recent are in the odometry window (>= 0)
  void Validate() const;
};

struct LoopCandidate {
  uint32_t node = 0;
  int votes = 0;
};

class LoopDetector {
 public:
  // `binary`: descriptors are CV_8U rows (Hamming).
  LoopDetector(LoopDetectorOptions options, bool binary);

  // The candidates of `node` (taken at `timestamp`), best first, then adds
  // its descriptors to the repository. Node ids increase by one per call.
  std::vector<LoopCandidate> QueryAndInsert(uint32_t node, double timestamp, const cv::Mat& descriptors);
  bool Enabled() const { return binary_; }
  size_t RepositorySize() const { return repository_.size(); }

 private:
  LoopDetectorOptions options_;
  bool binary_;
  FeatureRepository repository_;
  std::vector<double> node_times_;  // by node id
};

}  // namespace lowvis::slam
