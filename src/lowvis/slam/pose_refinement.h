// Refinement of a camera pose from 3-D points and their observations in an
// RGB-D frame: Levenberg-Marquardt (Ceres, Huber loss) on the reprojection
// errors (pixel noise sigma_px) and, where the observation has depth, the
// depth errors weighted by the Kinect's depth noise sigma(z) = 0.0012 +
// 0.0019 (z - 0.4)^2 m (Khoshelham & Elberink, Sensors 2012). The depth
// separates a small rotation from a translation, which the reprojection of
// points at similar depths alone confuses. Shared by the odometry and the
// link estimator. Pure and reentrant.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <vector>

#include "lowvis/geometry/camera.h"

namespace lowvis::slam {

// The Kinect depth noise model above (metres).
double KinectDepthSigma(double z);

// Refines *cam_from_world so that points[i] projects to the distorted pixel
// pixels[i] and, where depths[i] > 0, lies at that depth. Fewer than 6
// points: unchanged. Sizes must agree (std::invalid_argument).
void RefinePoseRgbd(const std::vector<Eigen::Vector3d>& points,
                    const std::vector<cv::Point2f>& pixels,
                    const std::vector<double>& depths,
                    const PinholeCamera& camera,
                    double sigma_px,
                    Eigen::Isometry3d* cam_from_world);

}  // namespace lowvis::slam
