#include "lowvis/geometry/homography.h"

#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>

#include "lowvis/core/error.h"

namespace lowvis {

RobustMethod ParseRobustMethod(const std::string& name) {
  if (name == "ransac") return RobustMethod::kRansac;
  if (name == "usac") return RobustMethod::kUsac;
  if (name == "magsac") return RobustMethod::kMagsac;
  ThrowBadArgument("method", "ransac, usac or magsac", name);
}

HomographyEstimate EstimateHomography(const std::vector<cv::Point2f>& from,
                                      const std::vector<cv::Point2f>& to,
                                      const HomographyOptions& options) {
  LOWVIS_CHECK_ARG(from.size() == to.size(), "to.size()", "from.size() = " + std::to_string(from.size()),
                   to.size());
  LOWVIS_CHECK_ARG(options.threshold_px > 0, "threshold_px", "> 0", options.threshold_px);
  LOWVIS_CHECK_ARG(options.confidence > 0 && options.confidence < 1, "confidence", "in (0, 1)",
                   options.confidence);
  LOWVIS_CHECK_ARG(options.max_iterations > 0, "max_iterations", "> 0", options.max_iterations);
  HomographyEstimate result;
  result.inliers.assign(from.size(), 0);
  if (from.size() < 4) return result;
  int method = cv::RANSAC;
  if (options.method == RobustMethod::kUsac) method = cv::USAC_DEFAULT;
  if (options.method == RobustMethod::kMagsac) method = cv::USAC_MAGSAC;
  cv::Mat mask;
  const cv::Mat H = cv::findHomography(from, to, method, options.threshold_px, mask,
                                       options.max_iterations, options.confidence);
  if (H.empty() || H.rows != 3 || H.cols != 3) return result;
  cv::Matx33d Hd;
  H.convertTo(cv::Mat(Hd, false), CV_64F);
  for (int i = 0; i < 9; ++i) {
    if (!std::isfinite(Hd.val[i])) return result;
  }
  result.ok = true;
  result.H = Hd;
  if (!mask.empty()) {
    for (size_t i = 0; i < from.size(); ++i) {
      result.inliers[i] = mask.at<uchar>(static_cast<int>(i)) != 0 ? 1 : 0;
      result.num_inliers += result.inliers[i];
    }
  }
  return result;
}

cv::Point2d ApplyHomography(const cv::Matx33d& H, const cv::Point2d& p) {
  const double w = H(2, 0) * p.x + H(2, 1) * p.y + H(2, 2);
  if (std::abs(w) < 1e-12) {
    const double inf = std::numeric_limits<double>::infinity();
    return {inf, inf};
  }
  return {(H(0, 0) * p.x + H(0, 1) * p.y + H(0, 2)) / w, (H(1, 0) * p.x + H(1, 1) * p.y + H(1, 2)) / w};
}

double CornerError(const cv::Matx33d& estimated, const cv::Matx33d& truth, cv::Size image1_size) {
  LOWVIS_CHECK_ARG(image1_size.width > 0 && image1_size.height > 0, "image1_size", "positive width and height",
                   image1_size);
  const double w = image1_size.width - 1.0;
  const double h = image1_size.height - 1.0;
  const cv::Point2d corners[4] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  double sum = 0;
  for (const cv::Point2d& c : corners) {
    const cv::Point2d a = ApplyHomography(estimated, c);
    const cv::Point2d b = ApplyHomography(truth, c);
    const double d = std::hypot(a.x - b.x, a.y - b.y);
    if (!std::isfinite(d)) return std::numeric_limits<double>::infinity();
    sum += d;
  }
  return sum / 4.0;
}

}  // namespace lowvis
