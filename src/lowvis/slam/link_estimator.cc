#include "lowvis/slam/link_estimator.h"

#include <vector>

#include "lowvis/core/error.h"
#include "lowvis/match/matcher.h"

namespace lowvis::slam {

void LinkEstimatorOptions::Validate() const {
  LOWVIS_CHECK_ARG(ratio > 0 && ratio <= 1, "ratio", "a value in (0, 1]", ratio);
  ransac.Validate();
  LOWVIS_CHECK_ARG(threads >= 0, "threads", ">= 0", threads);
}

LinkEstimate EstimateLink(const FrameFeatures& from, const FrameFeatures& to, int norm,
                          const LinkEstimatorOptions& options) {
  options.Validate();
  LinkEstimate out;
  if (from.keypoints.empty() || to.keypoints.empty()) return out;
  MatchOptions mo;
  mo.ratio = options.ratio;
  mo.threads = options.threads;
  // Query = `to`, train = `from`: every `to` keypoint keeps at most one match.
  const std::vector<cv::DMatch> matches = Match(to.descriptors, from.descriptors, norm, mo);
  std::vector<Eigen::Vector3d> in_to, in_from;
  for (const cv::DMatch& m : matches) {
    const auto q = static_cast<size_t>(m.queryIdx), t = static_cast<size_t>(m.trainIdx);
    if (!to.HasDepth(q) || !from.HasDepth(t)) continue;
    in_to.push_back(to.points_in_cam[q]);
    in_from.push_back(from.points_in_cam[t]);
  }
  out.matches = static_cast<int>(in_to.size());
  if (in_to.size() < 3) return out;
  // Points of `to` mapped onto the same points in `from`: from_T_to.
  const RigidRansacResult fit = EstimateRigidTransformRansac(in_to, in_from, options.ransac);
  out.ok = fit.ok;
  out.from_T_to = fit.to_from_from;
  out.information = fit.information;
  out.inliers = fit.num_inliers;
  out.rmse_m = fit.rmse_m;
  return out;
}

}  // namespace lowvis::slam
