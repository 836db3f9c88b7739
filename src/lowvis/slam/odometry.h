// The SLAM front end's visual odometry (Hartmann et al., ECMR 2013): the
// current frame is matched against the frames of a sliding window (the last
// `window_s` seconds, and at least the last `min_window_frames` frames);
// matches with depth on the window side give 3-D (world) - 2-D (current
// pixel) correspondences, and the pose comes from EPnP inside RANSAC with a
// Levenberg-Marquardt refinement on the inliers (lowvis_geometry's
// EstimatePoseEpnpRansac). When that fails the frame is lost, with a reason;
// the next frames try the window first and then relocalise against the
// keyframes given by AddKeyframe (most recent first).
//
// The window is kept as the set of its frames' distinct points: a keypoint
// that is an inlier match of a window point is that point seen again (its
// descriptor and, with depth, its position are refreshed), a keypoint with
// depth that matched nothing is a new point. Matching the current frame
// against these points is matching it against every frame of the window
// once per physical point, not once per frame that saw it: the same
// correspondences at a fraction of the cost, and a ratio test that is not
// defeated by the same point seen in several frames. The ratio test treats
// a second neighbour within `duplicate_radius_m` of the first as the same
// point (a point the window failed to merge).
//
// Poses are the odometry's own (world_from_cam of its first frame =
// identity): the back end never moves them, so the front end's result
// depends only on its input (determinism across threads).
//
// Thread contract: not reentrant; one thread drives an Odometry.
#pragma once

#include <Eigen/Geometry>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "lowvis/geometry/camera.h"
#include "lowvis/geometry/pnp.h"
#include "lowvis/slam/rgbd_frame.h"

namespace lowvis::slam {

struct OdometryOptions {
  double window_s = 0.5;             // frames of the last window_s seconds are matched (> 0)
  int min_window_frames = 5;         // ... and at least this many of the latest frames (>= 1)
  int max_window_frames = 30;        // ... and at most this many (>= min_window_frames)
  float ratio = 0.9f;                // Lowe ratio of the matches, in (0, 1]
  double duplicate_radius_m = 0.03;  // second neighbours this close to the first are the same point
  PnpRansacOptions pnp;              // EPnP RANSAC (its min_inliers: tracking succeeds)
  // After RANSAC the pose is refined on the inliers' reprojection and depth
  // errors (RefinePoseRgbd, pose_refinement.h).
  bool refine_with_depth = true;
  double refine_sigma_px = 1.0;       // pixel noise of the reprojection residuals (> 0)
  int relocalisation_keyframes = 40;  // keyframes tried when lost (most recent first)
  int threads = 1;                    // matcher threads (0 = all)
  void Validate() const;
};

enum class TrackingStatus { kOk, kRelocalised, kLost };
const char* TrackingStatusName(TrackingStatus status);

struct TrackingState {
  TrackingStatus status = TrackingStatus::kLost;
  std::string reason;  // why the frame is lost ("" when tracked)
  int matches = 0;     // 3-D-2-D correspondences given to RANSAC
  int inliers = 0;     // RANSAC inliers after refinement
};

struct OdometryResult {
  TrackingState state;
  // The frame's pose when tracked; when lost, the last tracked pose (a
  // constant-position guess: every frame has a pose).
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  bool tracked() const { return state.status != TrackingStatus::kLost; }
};

class Odometry {
 public:
  Odometry(OdometryOptions options, PinholeCamera camera, int descriptor_norm);

  // Tracks one frame (timestamps increasing). The very first frame with at
  // least pnp.min_inliers keypoints with depth starts the odometry at the
  // identity; frames before it are lost ("not initialised: ...").
  OdometryResult Track(const std::shared_ptr<const FrameFeatures>& frame);
  // Makes a tracked frame available for relocalisation.
  void AddKeyframe(const std::shared_ptr<const FrameFeatures>& frame,
                   const Eigen::Isometry3d& world_from_cam);
  bool initialised() const { return initialised_; }
  // Drops the window (the next frame must relocalise against the keyframes
  // or restart). Used after a long loss.
  void ResetWindow();
  // Restarts tracking at `frame` after a long loss: the window becomes this
  // frame alone at the last pose (its motion since the loss is unknown).
  // The caller links it to the graph with a weak link. Returns the pose.
  Eigen::Isometry3d Restart(const std::shared_ptr<const FrameFeatures>& frame);
  // Frames in the window now, and the distinct points they hold.
  size_t WindowSize() const { return window_times_.size(); }
  size_t WindowPoints() const { return points_.size(); }

  // A frame with a pose, its depth rows cached for matching.
  struct Reference {
    std::shared_ptr<const FrameFeatures> frame;
    Eigen::Isometry3d world_from_cam;
    cv::Mat descriptors;                        // the rows with depth
    std::vector<Eigen::Vector3d> points_world;  // their points in the world
  };
  static Reference MakeReference(const std::shared_ptr<const FrameFeatures>& frame,
                                 const Eigen::Isometry3d& world_from_cam);

 private:
  // EPnP RANSAC of `frame` against one keyframe; ok when enough inliers.
  PnpResult EstimateAgainst(const FrameFeatures& frame, const Reference& ref, int* matches) const;
  // EPnP RANSAC against the window's points; match[i] = the point of
  // keypoint i (-1: none) when it returns.
  PnpResult EstimateAgainstWindow(const FrameFeatures& frame, std::vector<int>* match, int* matches) const;
  // Adds a tracked frame to the window (points refreshed or created).
  void UpdateWindow(const FrameFeatures& frame,
                    const Eigen::Isometry3d& world_from_cam,
                    const std::vector<int>& match,
                    const std::vector<int>& inliers);

  OdometryOptions options_;
  PinholeCamera camera_;
  int norm_;
  bool initialised_ = false;
  // The window: its frames' times and its distinct points.
  std::deque<double> window_times_;
  cv::Mat point_descriptors_;            // one row per point
  std::vector<Eigen::Vector3d> points_;  // in the world
  std::vector<double> point_last_seen_;  // timestamp of the last frame that saw it
  std::vector<Reference> keyframes_;
  Eigen::Isometry3d last_pose_ = Eigen::Isometry3d::Identity();
};

}  // namespace lowvis::slam
