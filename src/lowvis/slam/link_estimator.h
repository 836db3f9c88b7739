// A link between two graph nodes (Hartmann et al., ECMR 2013; uzliti_slam's
// feature transformation estimator, ../shared/docs/SLAM_VPR.md §1.1): the
// descriptors of the two frames are matched (ratio test), the matches with
// depth on both sides give 3-D-3-D pairs, and a rigid motion is fitted by
// 3-point SVD RANSAC with a refit on the inliers (lowvis_geometry's
// EstimateRigidTransformRansac); the information matrix comes from the
// inlier residuals. Pure and reentrant.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lowvis/geometry/camera.h"
#include "lowvis/geometry/rigid_transform.h"
#include "lowvis/slam/rgbd_frame.h"

namespace lowvis::slam {

struct LinkEstimatorOptions {
  float ratio = 0.9f;         // Lowe ratio of the matches, in (0, 1]
  RigidRansacOptions ransac;  // its min_inliers (20) decides whether a link exists
  int threads = 1;            // matcher threads (0 = all)
  // Refine the SVD fit on the inliers' reprojection and depth in `to`
  // (RefinePoseRgbd; needs the camera).
  bool refine = true;
  double refine_sigma_px = 1.0;
  void Validate() const;
};

struct LinkEstimate {
  bool ok = false;
  // The pose of `to` in `from`'s camera frame (inverse(world_from_from) * world_from_to).
  Eigen::Isometry3d from_T_to = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  int matches = 0;  // 3-D-3-D pairs given to RANSAC
  int inliers = 0;
  double rmse_m = 0;
};

// Estimates the link from `from` to `to`; `norm` is the descriptors' norm;
// `camera` (may be null: no refinement) the frames' camera.
LinkEstimate EstimateLink(const FrameFeatures& from,
                          const FrameFeatures& to,
                          int norm,
                          const LinkEstimatorOptions& options = {},
                          const PinholeCamera* camera = nullptr);

}  // namespace lowvis::slam
