// Planar homographies: robust estimation (a thin wrapper over
// cv::findHomography) and the error measures of the HPatches homography
// protocol. Pixel centres are at integer coordinates. All functions are pure
// and reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// The robust estimator behind EstimateHomography.
enum class RobustMethod {
  kRansac,  // cv::RANSAC
  kUsac,    // cv::USAC_DEFAULT (LO-RANSAC with PROSAC sampling, OpenCV >= 4.5)
  kMagsac,  // cv::USAC_MAGSAC
};

// "ransac" | "usac" | "magsac" -> RobustMethod; std::invalid_argument otherwise.
RobustMethod ParseRobustMethod(const std::string& name);

struct HomographyOptions {
  // USAC (LO-RANSAC) by default: on graf 1-3 with ORB matches plain RANSAC
  // stops at a 149-inlier model (corner error 11.5 px), USAC finds 184 (2.2 px).
  RobustMethod method = RobustMethod::kUsac;
  double threshold_px = 3.0;  // maximum reprojection error of an inlier
  double confidence = 0.999;
  int max_iterations = 2000;
};

struct HomographyEstimate {
  bool ok = false;                // false: fewer than 4 points or no model found
  cv::Matx33d H = cv::Matx33d::eye();  // maps `from` to `to` (identity when !ok)
  std::vector<uint8_t> inliers;   // one flag per correspondence (all 0 when !ok)
  int num_inliers = 0;
};

// Estimates H with to ~ H from. Sizes must agree; fewer than 4 pairs gives
// ok == false (not an exception).
HomographyEstimate EstimateHomography(const std::vector<cv::Point2f>& from,
                                      const std::vector<cv::Point2f>& to,
                                      const HomographyOptions& options = {});

// H applied to p. A point mapped to the line at infinity (|w| < 1e-12)
// gives (inf, inf).
cv::Point2d ApplyHomography(const cv::Matx33d& H, const cv::Point2d& p);

// The HPatches corner error: the mean distance between the four image corners
// (0,0), (w-1,0), (w-1,h-1), (0,h-1) of image 1 mapped by `estimated` and by
// `truth`. Infinite if either maps a corner to infinity.
double CornerError(const cv::Matx33d& estimated, const cv::Matx33d& truth, cv::Size image1_size);

}  // namespace lowvis
