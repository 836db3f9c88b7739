#include "lowvis/geometry/camera.h"

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "lowvis/core/error.h"

namespace lowvis {

void PinholeCamera::Validate() const {
  LOWVIS_CHECK_ARG(std::isfinite(fx) && fx > 0, "camera.fx", "a finite value > 0", fx);
  LOWVIS_CHECK_ARG(std::isfinite(fy) && fy > 0, "camera.fy", "a finite value > 0", fy);
  LOWVIS_CHECK_ARG(std::isfinite(cx) && std::isfinite(cy),
                   "camera.cx/cy",
                   "finite values",
                   std::to_string(cx) + " " + std::to_string(cy));
  for (double d : distortion) {
    LOWVIS_CHECK_ARG(std::isfinite(d), "camera.distortion", "finite values", d);
  }
  LOWVIS_CHECK_ARG(width > 0 && height > 0,
                   "camera size",
                   "positive width and height",
                   std::to_string(width) + "x" + std::to_string(height));
}

cv::Mat PinholeCamera::K() const { return (cv::Mat_<double>(3, 3) << fx, 0, cx, 0, fy, cy, 0, 0, 1); }

cv::Mat PinholeCamera::DistortionCoeffs() const {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(0, i) = distortion[static_cast<size_t>(i)];
  return d;
}

bool PinholeCamera::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0) return true;
  }
  return false;
}

std::vector<cv::Point2d> PinholeCamera::Normalize(const std::vector<cv::Point2f>& pixels) const {
  std::vector<cv::Point2d> out(pixels.size());
  if (pixels.empty()) return out;
  if (!HasDistortion()) {
    for (size_t i = 0; i < pixels.size(); ++i) {
      out[i] = {(pixels[i].x - cx) / fx, (pixels[i].y - cy) / fy};
    }
    return out;
  }
  std::vector<cv::Point2d> in(pixels.begin(), pixels.end());
  cv::undistortPoints(in, out, K(), DistortionCoeffs());
  return out;
}

Eigen::Vector3d PinholeCamera::BackProject(const cv::Point2f& pixel, double depth_m) const {
  const cv::Point2d n = Normalize({pixel})[0];
  return {n.x * depth_m, n.y * depth_m, depth_m};
}

cv::Point2d PinholeCamera::Project(const Eigen::Vector3d& p) const {
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx * xd + cx, fy * yd + cy};
}

}  // namespace lowvis
