// An RGB-D frame and its features: keypoints from any KeypointDetector,
// descriptors from any DescriptorExtractor, and the camera-frame 3-D point of
// every keypoint back-projected from the registered depth image (NaN where
// the depth is missing or unreliable). The input of the SLAM front end
// (Hartmann et al., ECMR 2013: a graph SLAM whose descriptor can be swapped).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/geometry/camera.h"

namespace lowvis::slam {

// One input frame. `image`: 8-bit gray or BGR; `depth_m`: CV_32FC1 metres
// (0 or NaN = no depth) of the same size, registered to the image.
struct RgbdFrame {
  double timestamp = 0;  // seconds: when the image was taken
  cv::Mat image;
  cv::Mat depth_m;
  // When the depth was taken (NaN: with the image). A Kinect's depth and
  // colour streams are not synchronised (TUM fr1: up to 20 ms apart).
  double depth_timestamp = std::numeric_limits<double>::quiet_NaN();
};

struct DepthOptions {
  double min_depth_m = 0.3;  // closer depth is ignored (Kinect's minimum range)
  double max_depth_m = 6.0;  // farther depth is ignored (too noisy)
  // A keypoint whose 3x3 depth neighbourhood spans more than this fraction
  // of its depth lies on a depth edge; its depth is ignored.
  double max_edge_ratio = 0.05;
  void Validate() const;
};

// The features of one frame.
struct FrameFeatures {
  double timestamp = 0;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;                         // one row per keypoint
  std::vector<Eigen::Vector3d> points_in_cam;  // NaN where there is no depth
  int num_with_depth = 0;
  double extract_ms = 0;  // detection + description time
  bool HasDepth(size_t i) const { return !std::isnan(points_in_cam[i].z()); }
};

// Detects, describes and back-projects. `cam_from_depth_cam`, when given, is
// the camera's motion between the depth and the image (the pose of the depth
// camera in the image's camera frame, from the odometry's velocity): the
// depth of a keypoint is read where the rotation moved it in the depth
// image, and its point is moved into the image's frame. Without it the depth
// is taken as simultaneous with the image. std::invalid_argument naming the
// argument for an image that is not 8-bit 1/3/4-channel, a depth image that
// is not CV_32FC1, or sizes that differ from each other or from the camera.
// An empty or black image gives no keypoints (not an error).
FrameFeatures ExtractFrameFeatures(const RgbdFrame& frame,
                                   const PinholeCamera& camera,
                                   const KeypointDetector& detector,
                                   const DescriptorExtractor& extractor,
                                   const DepthOptions& options = {},
                                   const Eigen::Isometry3d* cam_from_depth_cam = nullptr);

}  // namespace lowvis::slam
