#include "lowvis/slam/rgbd_frame.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lowvis/core/error.h"
#include "lowvis/core/timer.h"

namespace lowvis::slam {

void DepthOptions::Validate() const {
  LOWVIS_CHECK_ARG(
      min_depth_m >= 0 && std::isfinite(min_depth_m), "min_depth_m", "a finite value >= 0", min_depth_m);
  LOWVIS_CHECK_ARG(max_depth_m > min_depth_m && std::isfinite(max_depth_m),
                   "max_depth_m",
                   "a finite value > min_depth_m",
                   max_depth_m);
  LOWVIS_CHECK_ARG(max_edge_ratio > 0, "max_edge_ratio", "> 0", max_edge_ratio);
}

namespace {

// The depth at a keypoint: the centre pixel when its 3x3 neighbourhood is
// complete and flat enough, else NaN.
double DepthAt(const cv::Mat& depth, const cv::Point2f& pt, const DepthOptions& o) {
  const int x = static_cast<int>(std::lround(pt.x)), y = static_cast<int>(std::lround(pt.y));
  if (x < 1 || y < 1 || x >= depth.cols - 1 || y >= depth.rows - 1) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double z = depth.at<float>(y, x);
  if (!(z >= o.min_depth_m && z <= o.max_depth_m)) return std::numeric_limits<double>::quiet_NaN();
  double lo = z, hi = z;
  for (int dy = -1; dy <= 1; ++dy) {
    const float* row = depth.ptr<float>(y + dy);
    for (int dx = -1; dx <= 1; ++dx) {
      const double v = row[x + dx];
      if (!(v > 0)) return std::numeric_limits<double>::quiet_NaN();
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (hi - lo > o.max_edge_ratio * z) return std::numeric_limits<double>::quiet_NaN();
  return z;
}

}  // namespace

FrameFeatures ExtractFrameFeatures(const RgbdFrame& frame,
                                   const PinholeCamera& camera,
                                   const KeypointDetector& detector,
                                   const DescriptorExtractor& extractor,
                                   const DepthOptions& options,
                                   const Eigen::Isometry3d* cam_from_depth_cam) {
  options.Validate();
  FrameFeatures out;
  out.timestamp = frame.timestamp;
  const cv::Mat& image = frame.image;
  LOWVIS_CHECK_ARG(image.empty() || image.depth() == CV_8U, "frame.image", "an 8-bit image", image.depth());
  LOWVIS_CHECK_ARG(frame.depth_m.empty() || frame.depth_m.type() == CV_32FC1,
                   "frame.depth_m",
                   "CV_32FC1 (metres)",
                   frame.depth_m.type());
  if (!image.empty() && !frame.depth_m.empty()) {
    LOWVIS_CHECK_ARG(image.size() == frame.depth_m.size(),
                     "frame.depth_m",
                     "the image size " + std::to_string(image.cols) + "x" + std::to_string(image.rows),
                     std::to_string(frame.depth_m.cols) + "x" + std::to_string(frame.depth_m.rows));
  }
  if (!image.empty()) {
    LOWVIS_CHECK_ARG(image.cols == camera.width && image.rows == camera.height,
                     "frame.image",
                     "the camera size " + std::to_string(camera.width) + "x" + std::to_string(camera.height),
                     std::to_string(image.cols) + "x" + std::to_string(image.rows));
  }
  const Timer timer;
  if (!image.empty()) {
    detector.Detect(image, &out.keypoints);
    extractor.Compute(image, &out.keypoints, &out.descriptors);
  }
  if (out.descriptors.empty()) {
    out.keypoints.clear();
    out.descriptors = cv::Mat(
        0,
        extractor.DescriptorType() == CV_8U ? extractor.DescriptorBytes() : extractor.DescriptorBytes() / 4,
        extractor.DescriptorType());
  }
  out.extract_ms = timer.ElapsedMs();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.points_in_cam.assign(out.keypoints.size(), Eigen::Vector3d(nan, nan, nan));
  if (frame.depth_m.empty() || out.keypoints.empty()) return out;
  // Where each keypoint is in the depth image: moved by the rotation between
  // the two exposures when it is known (its translation needs the depth).
  std::vector<cv::Point2f> lookup(out.keypoints.size());
  for (size_t i = 0; i < out.keypoints.size(); ++i) lookup[i] = out.keypoints[i].pt;
  if (cam_from_depth_cam != nullptr) {
    const Eigen::Matrix3d depth_from_cam = cam_from_depth_cam->linear().transpose();
    const std::vector<cv::Point2d> rays = camera.Normalize(lookup);
    for (size_t i = 0; i < rays.size(); ++i) {
      const Eigen::Vector3d r = depth_from_cam * Eigen::Vector3d(rays[i].x, rays[i].y, 1.0);
      if (r.z() <= 0) continue;
      const cv::Point2d p = camera.Project(r);
      lookup[i] = cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y));
    }
  }
  std::vector<cv::Point2f> pixels;
  std::vector<size_t> index;
  std::vector<double> depths;
  for (size_t i = 0; i < out.keypoints.size(); ++i) {
    const double z = DepthAt(frame.depth_m, lookup[i], options);
    if (std::isnan(z)) continue;
    pixels.push_back(lookup[i]);
    index.push_back(i);
    depths.push_back(z);
  }
  const std::vector<cv::Point2d> rays = camera.Normalize(pixels);
  for (size_t k = 0; k < index.size(); ++k) {
    Eigen::Vector3d p(rays[k].x * depths[k], rays[k].y * depths[k], depths[k]);
    if (cam_from_depth_cam != nullptr) p = *cam_from_depth_cam * p;
    out.points_in_cam[index[k]] = p;
  }
  out.num_with_depth = static_cast<int>(index.size());
  return out;
}

}  // namespace lowvis::slam
