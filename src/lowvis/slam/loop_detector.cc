#include "lowvis/slam/loop_detector.h"

#include <cmath>

#include "lowvis/core/error.h"

namespace lowvis::slam {

void LoopDetectorOptions::Validate() const {
  LOWVIS_CHECK_ARG(max_candidates >= 0, "max_candidates", ">= 0", max_candidates);
  LOWVIS_CHECK_ARG(exclude_recent_s >= 0 && std::isfinite(exclude_recent_s),
                   "exclude_recent_s",
                   "a finite value >= 0",
                   exclude_recent_s);
}

LoopDetector::LoopDetector(LoopDetectorOptions options, bool binary)
    : options_(options), binary_(binary), repository_(options.repository) {
  options_.Validate();
}

std::vector<LoopCandidate> LoopDetector::QueryAndInsert(uint32_t node,
                                                        double timestamp,
                                                        const cv::Mat& descriptors) {
  LOWVIS_CHECK_ARG(
      node == node_times_.size(), "node", "the next node id " + std::to_string(node_times_.size()), node);
  node_times_.push_back(timestamp);
  std::vector<LoopCandidate> out;
  if (!binary_ || descriptors.rows == 0) return out;
  const std::vector<PlaceVote> votes = repository_.QueryAndInsert(node, descriptors, -1);
  for (const PlaceVote& v : votes) {
    if (v.place >= node) continue;
    if (timestamp - node_times_[v.place] < options_.exclude_recent_s) continue;
    out.push_back({v.place, v.votes});
    if (static_cast<int>(out.size()) >= options_.max_candidates) break;
  }
  return out;
}

}  // namespace lowvis::slam
