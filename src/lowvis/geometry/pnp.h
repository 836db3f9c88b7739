// Camera pose from 3-D-2-D correspondences: EPnP (Lepetit et al., IJCV 2009)
// inside RANSAC (cv::solvePnPRansac with SOLVEPNP_EPNP), then a
// Levenberg-Marquardt refinement of the reprojection error on the inliers
// (cv::solvePnPRefineLM). Pixels are undistorted once up front, so RANSAC
// scores normalised coordinates and the threshold is converted from pixels
// with the mean focal length. Pure and reentrant; deterministic
// (OpenCV's RANSAC draws from a fixed seed).
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <vector>

#include "lowvis/geometry/camera.h"

namespace lowvis {

struct PnpRansacOptions {
  double reprojection_px = 3.0;  // inlier threshold (pixels), > 0
  int max_iterations = 100;      // RANSAC iterations, >= 1
  double confidence = 0.99;      // RANSAC confidence, in (0, 1)
  int min_inliers = 15;          // fewer inliers: not ok, >= 4
  bool refine = true;            // LM refinement on the inliers
  void Validate() const;
};

struct PnpResult {
  bool ok = false;  // >= min_inliers found
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
  std::vector<int> inliers;  // indices into the input
  int num_inliers = 0;
  double rms_px = 0;  // RMS reprojection error of the inliers (pixels, undistorted)
};

// `points_in_world[i]` is seen at the distorted pixel `pixels[i]`. Fewer than
// 4 correspondences (or any mismatch in sizes: std::invalid_argument) give
// ok = false.
PnpResult EstimatePoseEpnpRansac(const std::vector<Eigen::Vector3d>& points_in_world,
                                 const std::vector<cv::Point2f>& pixels,
                                 const PinholeCamera& camera,
                                 const PnpRansacOptions& options = {});

}  // namespace lowvis
