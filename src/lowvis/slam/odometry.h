// The SLAM front end's visual odometry (Hartmann et al., ECMR 2013): the
// current frame is matched against every frame of a sliding window (the
// last `window_s` seconds, and at least the last `min_window_frames` frames);
// the matches with depth on the window side give 3-D (window frame, in the
// odometry's world) - 2-D (current pixel) correspondences, each current
// keypoint keeping its best match over the window; the pose comes from EPnP
// inside RANSAC with a Levenberg-Marquardt refinement on the inliers
// (lowvis_geometry's EstimatePoseEpnpRansac). When that fails the frame is
// lost, with a reason; the next frames try the window first and then
// relocalise against the keyframes given by AddKeyframe (most recent first).
//
// Poses are the odometry's own (world_from_cam of its first frame =
// identity): the back end never moves them, so the front end's result
// depends only on its input (determinism across threads).
//
// Thread contract: not reentrant; one thread drives an Odometry.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lowvis/geometry/camera.h"
#include "lowvis/geometry/pnp.h"
#include "lowvis/slam/rgbd_frame.h"

namespace lowvis::slam {

struct OdometryOptions {
  double window_s = 0.5;         // frames of the last window_s seconds are matched (> 0)
  int min_window_frames = 5;     // ... and at least this many of the latest frames (>= 1)
  int max_window_frames = 30;    // ... and at most this many (>= min_window_frames)
  float ratio = 0.9f;            // Lowe ratio of each frame-to-frame match, in (0, 1]
  PnpRansacOptions pnp;          // EPnP RANSAC (its min_inliers: tracking succeeds)
  int relocalisation_keyframes = 40;  // keyframes tried when lost (most recent first)
  int threads = 1;               // matcher threads (0 = all)
  void Validate() const;
};

enum class TrackingStatus { kOk, kRelocalised, kLost };
const char* TrackingStatusName(TrackingStatus status);

struct TrackingState {
  TrackingStatus status = TrackingStatus::kLost;
  std::string reason;   // why the frame is lost ("" when tracked)
  int matches = 0;      // 3-D-2-D correspondences given to RANSAC
  int inliers = 0;      // RANSAC inliers after refinement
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
  void ResetWindow() { window_.clear(); }
  // Restarts tracking at `frame` after a long loss: the window becomes this
  // frame alone at the last pose (its motion since the loss is unknown).
  // The caller links it to the graph with a weak link. Returns the pose.
  Eigen::Isometry3d Restart(const std::shared_ptr<const FrameFeatures>& frame);
  // Frames in the window now.
  size_t WindowSize() const { return window_.size(); }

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
  // EPnP RANSAC of `frame` against the references; ok when enough inliers.
  PnpResult Estimate(const FrameFeatures& frame, const std::vector<const Reference*>& refs,
                     int* matches) const;

  OdometryOptions options_;
  PinholeCamera camera_;
  int norm_;
  bool initialised_ = false;
  std::deque<Reference> window_;
  std::vector<Reference> keyframes_;
  Eigen::Isometry3d last_pose_ = Eigen::Isometry3d::Identity();
};

}  // namespace lowvis::slam
