// A pinhole camera with OpenCV's radial-tangential distortion (k1 k2 p1 p2 k3),
// as the TUM RGB-D benchmark calibrates its Kinects. Pixel centres are at
// integer coordinates. All functions are pure and reentrant.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <vector>

namespace lowvis {

struct PinholeCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // intrinsics in pixels
  std::array<double, 5> distortion{};     // k1 k2 p1 p2 k3 (all 0: no distortion)
  int width = 640, height = 480;          // image size in pixels

  // Throws std::invalid_argument unless fx, fy > 0, every value is finite and
  // the size is positive.
  void Validate() const;
  // The 3x3 camera matrix K (CV_64F).
  cv::Mat K() const;
  // The 1x5 distortion vector (CV_64F), OpenCV's order.
  cv::Mat DistortionCoeffs() const;
  bool HasDistortion() const;
  // Undistorted normalised coordinates (x/z, y/z) of distorted pixels.
  std::vector<cv::Point2d> Normalize(const std::vector<cv::Point2f>& pixels) const;
  // The camera-frame point of a pixel seen at depth z (metres, > 0), through
  // the undistorted ray.
  Eigen::Vector3d BackProject(const cv::Point2f& pixel, double depth_m) const;
  // The distorted pixel of a camera-frame point (z > 0).
  cv::Point2d Project(const Eigen::Vector3d& point_in_cam) const;
};

}  // namespace lowvis
