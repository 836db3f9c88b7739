#include "lowvis/slam/link_estimator.h"

#include <vector>

#include "lowvis/core/error.h"
#include "lowvis/match/matcher.h"
#include "lowvis/slam/pose_refinement.h"

namespace lowvis::slam {

void LinkEstimatorOptions::Validate() const {
  LOWVIS_CHECK_ARG(ratio > 0 && ratio <= 1, "ratio", "a value in (0, 1]", ratio);
  ransac.Validate();
  LOWVIS_CHECK_ARG(threads >= 0, "threads", ">= 0", threads);
  LOWVIS_CHECK_ARG(refine_sigma_px > 0, "refine_sigma_px", "> 0", refine_sigma_px);
}

LinkEstimate EstimateLink(const FrameFeatures& from,
                          const FrameFeatures& to,
                          int norm,
                          const LinkEstimatorOptions& options,
                          const PinholeCamera* camera) {
  options.Validate();
  LinkEstimate out;
  if (from.keypoints.empty() || to.keypoints.empty()) return out;
  MatchOptions mo;
  mo.ratio = options.ratio;
  mo.threads = options.threads;
  // Query = `to`, train = `from`: every `to` keypoint keeps at most one match.
  const std::vector<cv::DMatch> matches = Match(to.descriptors, from.descriptors, norm, mo);
  std::vector<Eigen::Vector3d> in_to, in_from;
  std::vector<size_t> to_keypoint;
  for (const cv::DMatch& m : matches) {
    const auto q = static_cast<size_t>(m.queryIdx), t = static_cast<size_t>(m.trainIdx);
    if (!to.HasDepth(q) || !from.HasDepth(t)) continue;
    in_to.push_back(to.points_in_cam[q]);
    in_from.push_back(from.points_in_cam[t]);
    to_keypoint.push_back(q);
  }
  out.matches = static_cast<int>(in_to.size());
  if (in_to.size() < 3) return out;
  // Points of `to` mapped onto the same points in `from`: from_T_to.
  const RigidRansacResult fit = EstimateRigidTransformRansac(in_to, in_from, options.ransac);
  out.ok = fit.ok;
  out.from_T_to = fit.to_from_from;
  if (fit.ok && options.refine && camera != nullptr) {
    // The inliers' reprojection and depth in `to` (RefinePoseRgbd) refine the
    // SVD fit; the information stays the fit's.
    std::vector<Eigen::Vector3d> points;
    std::vector<cv::Point2f> pixels;
    std::vector<double> depths;
    for (size_t i = 0; i < fit.inliers.size(); ++i) {
      if (!fit.inliers[i]) continue;
      points.push_back(in_from[i]);
      pixels.push_back(to.keypoints[to_keypoint[i]].pt);
      depths.push_back(in_to[i].z());
    }
    Eigen::Isometry3d to_from_from = fit.to_from_from.inverse();
    RefinePoseRgbd(points, pixels, depths, *camera, options.refine_sigma_px, &to_from_from);
    out.from_T_to = to_from_from.inverse();
  }
  out.information = fit.information;
  out.inliers = fit.num_inliers;
  out.rmse_m = fit.rmse_m;
  return out;
}

}  // namespace lowvis::slam
