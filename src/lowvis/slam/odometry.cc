#include "lowvis/slam/odometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lowvis/core/error.h"
#include "lowvis/match/matcher.h"
#include "lowvis/slam/pose_refinement.h"

namespace lowvis::slam {

void OdometryOptions::Validate() const {
  LOWVIS_CHECK_ARG(window_s > 0 && std::isfinite(window_s), "window_s", "a finite value > 0", window_s);
  LOWVIS_CHECK_ARG(min_window_frames >= 1, "min_window_frames", ">= 1", min_window_frames);
  LOWVIS_CHECK_ARG(max_window_frames >= min_window_frames,
                   "max_window_frames",
                   ">= min_window_frames (" + std::to_string(min_window_frames) + ")",
                   max_window_frames);
  LOWVIS_CHECK_ARG(ratio > 0 && ratio <= 1, "ratio", "a value in (0, 1]", ratio);
  LOWVIS_CHECK_ARG(duplicate_radius_m >= 0, "duplicate_radius_m", ">= 0", duplicate_radius_m);
  pnp.Validate();
  LOWVIS_CHECK_ARG(refine_sigma_px > 0, "refine_sigma_px", "> 0", refine_sigma_px);
  LOWVIS_CHECK_ARG(
      relocalisation_keyframes >= 0, "relocalisation_keyframes", ">= 0", relocalisation_keyframes);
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
  LOWVIS_CHECK_ARG(norm_ == cv::NORM_HAMMING || norm_ == cv::NORM_L2,
                   "descriptor_norm",
                   "cv::NORM_HAMMING or cv::NORM_L2",
                   norm_);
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
  ref.descriptors.create(static_cast<int>(rows.size()), frame->descriptors.cols, frame->descriptors.type());
  ref.points_world.reserve(rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    frame->descriptors.row(rows[k]).copyTo(ref.descriptors.row(static_cast<int>(k)));
    ref.points_world.push_back(world_from_cam * frame->points_in_cam[static_cast<size_t>(rows[k])]);
  }
  return ref;
}

PnpResult Odometry::EstimateAgainst(const FrameFeatures& frame, const Reference& ref, int* matches) const {
  *matches = 0;
  if (ref.descriptors.rows == 0 || frame.keypoints.empty()) return {};
  MatchOptions mo;
  mo.ratio = options_.ratio;
  mo.threads = options_.threads;
  const std::vector<cv::DMatch> m = Match(frame.descriptors, ref.descriptors, norm_, mo);
  std::vector<Eigen::Vector3d> object;
  std::vector<cv::Point2f> pixels;
  for (const cv::DMatch& d : m) {
    object.push_back(ref.points_world[static_cast<size_t>(d.trainIdx)]);
    pixels.push_back(frame.keypoints[static_cast<size_t>(d.queryIdx)].pt);
  }
  *matches = static_cast<int>(object.size());
  return EstimatePoseEpnpRansac(object, pixels, camera_, options_.pnp);
}

PnpResult Odometry::EstimateAgainstWindow(const FrameFeatures& frame,
                                          std::vector<int>* match,
                                          int* matches) const {
  const size_t n = frame.keypoints.size();
  match->assign(n, -1);
  *matches = 0;
  if (n == 0 || points_.empty()) return {};
  std::vector<std::vector<cv::DMatch>> knn;
  KnnMatch(frame.descriptors, point_descriptors_, norm_, 2, options_.threads, &knn);
  std::vector<Eigen::Vector3d> object;
  std::vector<cv::Point2f> pixels;
  std::vector<int> keypoint_of;
  const double r2 = options_.duplicate_radius_m * options_.duplicate_radius_m;
  for (size_t i = 0; i < n; ++i) {
    if (knn[i].empty()) continue;
    const cv::DMatch& best = knn[i][0];
    if (knn[i].size() > 1) {
      const cv::DMatch& second = knn[i][1];
      const bool same_point =
          (points_[static_cast<size_t>(best.trainIdx)] - points_[static_cast<size_t>(second.trainIdx)])
              .squaredNorm() <= r2;
      if (!same_point && !(best.distance < options_.ratio * second.distance)) continue;
    }
    (*match)[i] = best.trainIdx;
    object.push_back(points_[static_cast<size_t>(best.trainIdx)]);
    pixels.push_back(frame.keypoints[i].pt);
    keypoint_of.push_back(static_cast<int>(i));
  }
  *matches = static_cast<int>(object.size());
  PnpResult r = EstimatePoseEpnpRansac(object, pixels, camera_, options_.pnp);
  if (r.ok && options_.refine_with_depth) {
    std::vector<Eigen::Vector3d> world;
    std::vector<int> keypoints;
    for (int k : r.inliers) {
      world.push_back(object[static_cast<size_t>(k)]);
      keypoints.push_back(keypoint_of[static_cast<size_t>(k)]);
    }
    std::vector<cv::Point2f> pixels_in;
    std::vector<double> depths;
    for (int k : keypoints) {
      const auto i = static_cast<size_t>(k);
      pixels_in.push_back(frame.keypoints[i].pt);
      depths.push_back(frame.HasDepth(i) ? frame.points_in_cam[i].z() : 0.0);
    }
    RefinePoseRgbd(world, pixels_in, depths, camera_, options_.refine_sigma_px, &r.cam_from_world);
  }
  // Inliers as keypoint indices.
  for (int& k : r.inliers) k = keypoint_of[static_cast<size_t>(k)];
  return r;
}

void Odometry::UpdateWindow(const FrameFeatures& frame,
                            const Eigen::Isometry3d& world_from_cam,
                            const std::vector<int>& match,
                            const std::vector<int>& inliers) {
  const double t = frame.timestamp;
  window_times_.push_back(t);
  // The window: the last window_s seconds, at least min_window_frames, at most max_window_frames.
  while (window_times_.size() > static_cast<size_t>(options_.min_window_frames) &&
         (t - window_times_.front() > options_.window_s ||
          window_times_.size() > static_cast<size_t>(options_.max_window_frames))) {
    window_times_.pop_front();
  }
  const double oldest = window_times_.front();
  // Inliers refresh the points they matched; unmatched keypoints with depth are new points.
  std::vector<uint8_t> is_inlier(frame.keypoints.size(), 0);
  for (int k : inliers) is_inlier[static_cast<size_t>(k)] = 1;
  std::vector<int> fresh;
  for (size_t i = 0; i < frame.keypoints.size(); ++i) {
    const int p = match.empty() ? -1 : match[i];
    if (is_inlier[i] && p >= 0) {
      const auto pi = static_cast<size_t>(p);
      frame.descriptors.row(static_cast<int>(i)).copyTo(point_descriptors_.row(p));
      point_last_seen_[pi] = t;
      if (frame.HasDepth(i)) points_[pi] = world_from_cam * frame.points_in_cam[i];
    } else if (p < 0 && frame.HasDepth(i)) {
      fresh.push_back(static_cast<int>(i));
    }
  }
  // Drop the points no frame of the window saw, then append the new ones.
  cv::Mat kept_descriptors(0, frame.descriptors.cols, frame.descriptors.type());
  std::vector<Eigen::Vector3d> kept_points;
  std::vector<double> kept_seen;
  std::vector<int> keep;
  for (size_t p = 0; p < points_.size(); ++p) {
    if (point_last_seen_[p] >= oldest) keep.push_back(static_cast<int>(p));
  }
  const int rows = static_cast<int>(keep.size() + fresh.size());
  kept_descriptors.create(rows, frame.descriptors.cols, frame.descriptors.type());
  kept_points.reserve(static_cast<size_t>(rows));
  kept_seen.reserve(static_cast<size_t>(rows));
  int r = 0;
  for (int p : keep) {
    point_descriptors_.row(p).copyTo(kept_descriptors.row(r++));
    kept_points.push_back(points_[static_cast<size_t>(p)]);
    kept_seen.push_back(point_last_seen_[static_cast<size_t>(p)]);
  }
  for (int i : fresh) {
    frame.descriptors.row(i).copyTo(kept_descriptors.row(r++));
    kept_points.push_back(world_from_cam * frame.points_in_cam[static_cast<size_t>(i)]);
    kept_seen.push_back(t);
  }
  point_descriptors_ = kept_descriptors;
  points_ = std::move(kept_points);
  point_last_seen_ = std::move(kept_seen);
}

void Odometry::ResetWindow() {
  window_times_.clear();
  points_.clear();
  point_last_seen_.clear();
  point_descriptors_ = cv::Mat();
}

void Odometry::AddKeyframe(const std::shared_ptr<const FrameFeatures>& frame,
                           const Eigen::Isometry3d& world_from_cam) {
  keyframes_.push_back(MakeReference(frame, world_from_cam));
}

Eigen::Isometry3d Odometry::Restart(const std::shared_ptr<const FrameFeatures>& frame) {
  ResetWindow();
  UpdateWindow(*frame, last_pose_, {}, {});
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
                            " keypoints with depth (need " + std::to_string(options_.pnp.min_inliers) + ")";
      return result;
    }
    initialised_ = true;
    last_pose_ = Eigen::Isometry3d::Identity();
    result.world_from_cam = last_pose_;
    result.state.status = TrackingStatus::kOk;
    UpdateWindow(*frame, last_pose_, {}, {});
    return result;
  }
  PnpResult pnp;
  std::vector<int> match;
  int matches = 0;
  if (frame->keypoints.empty()) {
    result.state.reason = "no keypoints";
  } else if (!points_.empty()) {
    pnp = EstimateAgainstWindow(*frame, &match, &matches);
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
    // Relocalisation against the keyframes, most recent first; the most inliers win.
    PnpResult best;
    int best_matches = 0;
    const int tries = std::min(options_.relocalisation_keyframes, static_cast<int>(keyframes_.size()));
    for (int k = 0; k < tries; ++k) {
      const Reference& kf = keyframes_[keyframes_.size() - 1 - static_cast<size_t>(k)];
      int m = 0;
      PnpResult candidate = EstimateAgainst(*frame, kf, &m);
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
      ResetWindow();  // the window no longer connects to this frame
      match.clear();
      pnp.inliers.clear();
    } else if (tries > 0) {
      result.state.reason += "; relocalisation against " + std::to_string(tries) + " keyframes failed";
    }
  }
  if (!pnp.ok) return result;  // lost: the last pose stands
  last_pose_ = pnp.cam_from_world.inverse();
  result.world_from_cam = last_pose_;
  result.state.status = status;
  UpdateWindow(*frame, last_pose_, match, pnp.inliers);
  return result;
}

}  // namespace lowvis::slam
