#include "lowvis/geometry/pnp.h"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "lowvis/core/error.h"

namespace lowvis {

void PnpRansacOptions::Validate() const {
  LOWVIS_CHECK_ARG(reprojection_px > 0 && std::isfinite(reprojection_px),
                   "reprojection_px",
                   "a finite value > 0",
                   reprojection_px);
  LOWVIS_CHECK_ARG(max_iterations >= 1, "max_iterations", ">= 1", max_iterations);
  LOWVIS_CHECK_ARG(confidence > 0 && confidence < 1, "confidence", "a value in (0, 1)", confidence);
  LOWVIS_CHECK_ARG(min_inliers >= 4, "min_inliers", ">= 4", min_inliers);
}

PnpResult EstimatePoseEpnpRansac(const std::vector<Eigen::Vector3d>& points_in_world,
                                 const std::vector<cv::Point2f>& pixels,
                                 const PinholeCamera& camera,
                                 const PnpRansacOptions& options) {
  options.Validate();
  LOWVIS_CHECK_ARG(points_in_world.size() == pixels.size(),
                   "pixels",
                   "as many pixels as points (" + std::to_string(points_in_world.size()) + ")",
                   pixels.size());
  PnpResult result;
  if (points_in_world.size() < 4) return result;
  const std::vector<cv::Point2d> normalized = camera.Normalize(pixels);
  std::vector<cv::Point3d> object(points_in_world.size());
  for (size_t i = 0; i < object.size(); ++i) {
    object[i] = {points_in_world[i].x(), points_in_world[i].y(), points_in_world[i].z()};
  }
  const cv::Mat identity = cv::Mat::eye(3, 3, CV_64F);
  const double focal = 0.5 * (camera.fx + camera.fy);
  const double threshold = options.reprojection_px / focal;
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  bool found = false;
  try {
    found = cv::solvePnPRansac(object,
                               normalized,
                               identity,
                               cv::noArray(),
                               rvec,
                               tvec,
                               false,
                               options.max_iterations,
                               static_cast<float>(threshold),
                               options.confidence,
                               inliers,
                               cv::SOLVEPNP_EPNP);
  } catch (const cv::Exception&) {
    found = false;  // degenerate configurations make EPnP throw; not an input error
  }
  if (!found || static_cast<int>(inliers.size()) < options.min_inliers) return result;
  std::vector<cv::Point3d> in_object;
  std::vector<cv::Point2d> in_image;
  in_object.reserve(inliers.size());
  in_image.reserve(inliers.size());
  for (int i : inliers) {
    in_object.push_back(object[static_cast<size_t>(i)]);
    in_image.push_back(normalized[static_cast<size_t>(i)]);
  }
  if (options.refine) {
    cv::solvePnPRefineLM(in_object, in_image, identity, cv::noArray(), rvec, tvec);
  }
  cv::Mat rotation;
  cv::Rodrigues(rvec, rotation);
  Eigen::Matrix3d r;
  cv::cv2eigen(rotation, r);
  Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  if (!r.allFinite() || !t.allFinite()) return result;
  result.cam_from_world.linear() = r;
  result.cam_from_world.translation() = t;
  // Re-collect the inliers under the refined pose, with the same threshold.
  double sum_sq = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    const Eigen::Vector3d p = result.cam_from_world * points_in_world[i];
    if (p.z() <= 0) continue;
    const double dx = p.x() / p.z() - normalized[i].x, dy = p.y() / p.z() - normalized[i].y;
    const double e2 = dx * dx + dy * dy;
    if (e2 < threshold * threshold) {
      result.inliers.push_back(static_cast<int>(i));
      sum_sq += e2;
    }
  }
  result.num_inliers = static_cast<int>(result.inliers.size());
  result.ok = result.num_inliers >= options.min_inliers;
  result.rms_px = result.num_inliers > 0 ? focal * std::sqrt(sum_sq / result.num_inliers) : 0;
  return result;
}

}  // namespace lowvis
