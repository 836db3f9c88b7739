#include "lowvis/slam/odometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lowvis/core/error.h"
#include "lowvis/match/matcher.h"

namespace lowvis::slam {

void OdometryOptions::Validate() const {
  LOWVIS_CHECK_ARG(window_s > 0 && std::isfinite(window_s), "window_s", "a finite value > 0",
                   window_s);
  LOWVIS_CHECK_ARG(min_window_frames >= 1, "min_window_frames", ">= 1", min_window_frames);
  LOWVIS_CHECK_ARG(max_window_frames >= min_window_frames, "max_window_frames",
                   ">= min_window_frames (" + std::to_string(min_window_frames) + ")",
                   max_window_frames);
  LOWVIS_CHECK_ARG(ratio > 0 && ratio <= 1, "ratio", "a value in (0, 1]", ratio);
  pnp.Validate();
  LOWVIS_CHECK_ARG(relocalisation_keyframes >= 0, "relocalisation_keyframes", ">= 0",
                   relocalisation_keyframes);
  LOWVIS_CHECK_ARG(threads >= 0, "threads", ">= 0", threads);
}

const char* TrackingStatusName(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kOk:
      return "ok";
    case TrackingStatus::kRelocalised:
      return "relocalised";
    case TrackingStatus::kLost:
      return "lost";
  }
  return "?";
}

Odometry::Odometry(OdometryOptions options, PinholeCamera camera, int descriptor_norm)
    : options_(options), camera_(camera), norm_(descriptor_norm) {
  options_.Validate();
  camera_.Validate();
  LOWVIS_CHECK_ARG(norm_ == cv::NORM_HAMMING || norm_ == cv::NORM_L2, "descriptor_norm",
                   "cv::NORM_HAMMING or cv::NORM_L2", norm_);
}

Odometry::Reference Odometry::MakeReference(const std::shared_ptr<const FrameFeatures>& frame,
                                            const Eigen::Isometry3d& world_from_cam) {
  Reference ref;
  ref.frame = frame;
  ref.world_from_cam = world_from_cam;
  std::vector<int> rows;
  for (size_t i = 0; i < frame->keypoints.size(); ++i) {
    if (frame->HasDepth(i)) rows.push_back(static_cast<int>(i));
  }
  ref.descriptors.create(static_cast<int>(rows.size()), frame->descriptors.cols,
                         frame->descriptors.type());
  ref.points_world.reserve(rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    frame->descriptors.row(rows[k]).copyTo(ref.descriptors.row(static_cast<int>(k)));
    ref.points_world.push_back(world_from_cam * frame->points_in_cam[static_cast<size_t>(rows[k])]);
  }
  return ref;
}

PnpResult Odometry::Estimate(const FrameFeatures& frame, const std::vector<const Reference*>& refs,
                             int* matches) const {
  const size_t n = frame.keypoints.size();
  // Best match of every current keypoint over all references.
  std::vector<float> best(n, std::numeric_limits<float>::infinity());
  std::vector<Eigen::Vector3d> point(n);
  MatchOptions mo;
  mo.ratio = options_.ratio;
  mo.threads = options_.threads;
  for (const Reference* ref : refs) {
    if (ref->descriptors.rows == 0 || n == 0) continue;
    const std::vector<cv::DMatch> m = Match(frame.descriptors, ref->descriptors, norm_, mo);
    for (const cv::DMatch& d : m) {
      const auto q = static_cast<size_t>(d.queryIdx);
      if (d.distance < best[q]) {
        best[q] = d.distance;
        point[q] = ref->points_world[static_cast<size_t>(d.trainIdx)];
      }
    }
  }
  std::vector<Eigen::Vector3d> object;
  std::vector<cv::Point2f> pixels;
  for (size_t i = 0; i < n; ++i) {
    if (std::isinf(best[i])) continue;
    object.push_back(point[i]);
    pixels.push_back(frame.keypoints[i].pt);
  }
  *matches = static_cast<int>(object.size());
  return EstimatePoseEpnpRansac(object, pixels, camera_, options_.pnp);
}

void Odometry::AddKeyframe(const std::shared_ptr<const FrameFeatures>& frame,
                           const Eigen::Isometry3d& world_from_cam) {
  keyframes_.push_back(MakeReference(frame, world_from_cam));
}

Eigen::Isometry3d Odometry::Restart(const std::shared_ptr<const FrameFeatures>& frame) {
  window_.clear();
  window_.push_back(MakeReference(frame, last_pose_));
  initialised_ = true;
  return last_pose_;
}

OdometryResult Odometry::Track(const std::shared_ptr<const FrameFeatures>& frame) {
  LOWVIS_CHECK_ARG(frame != nullptr, "frame", "a frame", "null");
  OdometryResult result;
  result.world_from_cam = last_pose_;
  if (!initialised_) {
    if (frame->num_with_depth < options_.pnp.min_inliers) {
      result.state.reason = "not initialised: " + std::to_string(frame->num_with_depth) +
                            " keypoints with depth (need " +
                            std::to_string(options_.pnp.min_inliers) + ")";
      return result;
    }
    initialised_ = true;
    last_pose_ = Eigen::Isometry3d::Identity();
    result.world_from_cam = last_pose_;
    result.state.status = TrackingStatus::kOk;
    window_.push_back(MakeReference(frame, last_pose_));
    return result;
  }
  // The window: the last window_s seconds, at least min_window_frames.
  while (window_.size() > static_cast<size_t>(options_.min_window_frames) &&
         (frame->timestamp - window_.front().frame->timestamp > options_.window_s ||
          window_.size() > static_cast<size_t>(options_.max_window_frames))) {
    window_.pop_front();
  }
  PnpResult pnp;
  int matches = 0;
  if (frame->keypoints.empty()) {
    result.state.reason = "no keypoints";
  } else if (!window_.empty()) {
    std::vector<const Reference*> refs;
    for (const Reference& r : window_) refs.push_back(&r);
    pnp = Estimate(*frame, refs, &matches);
    result.state.matches = matches;
    result.state.inliers = pnp.num_inliers;
    if (!pnp.ok) {
      result.state.reason = "window: " + std::to_string(pnp.num_inliers) + " inliers of " +
                            std::to_string(matches) + " matches (need " +
                            std::to_string(options_.pnp.min_inliers) + ")";
    }
  } else {
    result.state.reason = "window empty";
  }
  TrackingStatus status = TrackingStatus::kOk;
  if (!pnp.ok && !frame->keypoints.empty()) {
    // Relocalisation against the keyframes, most recent first; the best wins.
    PnpResult best;
    int best_matches = 0;
    const int tries =
        std::min(options_.relocalisation_keyframes, static_cast<int>(keyframes_.size()));
    for (int k = 0; k < tries; ++k) {
      const Reference& kf = keyframes_[keyframes_.size() - 1 - static_cast<size_t>(k)];
      int m = 0;
      PnpResult candidate = Estimate(*frame, {&kf}, &m);
      if (candidate.ok && candidate.num_inliers > best.num_inliers) {
        best = std::move(candidate);
        best_matches = m;
      }
    }
    if (best.ok) {
      pnp = std::move(best);
      result.state.matches = best_matches;
      result.state.inliers = pnp.num_inliers;
      result.state.reason.clear();
      status = TrackingStatus::kRelocalised;
      window_.clear();  // the window no longer connects to this frame
    } else if (tries > 0) {
      result.state.reason += "; relocalisation against " + std::to_string(tries) +
                             " keyframes failed";
    }
  }
  if (!pnp.ok) return result;  // lost: the last pose stands
  last_pose_ = pnp.cam_from_world.inverse();
  result.world_from_cam = last_pose_;
  result.state.status = status;
  window_.push_back(MakeReference(frame, last_pose_));
  return result;
}

}  // namespace lowvis::slam
