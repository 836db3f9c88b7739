#include "lowvis/geometry/homography.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "lowvis/core/rng.h"

namespace lowvis {
namespace {

TEST(ApplyHomography, MapsHandComputedPoint) {
  const cv::Matx33d H(2, 0, 1, 0, 3, -2, 0, 0, 1);
  const cv::Point2d p = ApplyHomography(H, {1.5, 2});
  EXPECT_DOUBLE_EQ(p.x, 4.0);
  EXPECT_DOUBLE_EQ(p.y, 4.0);
  const cv::Matx33d P(1, 0, 0, 0, 1, 0, 0.5, 0, 1);  // w = 0.5 x + 1
  const cv::Point2d q = ApplyHomography(P, {2, 4});
  EXPECT_DOUBLE_EQ(q.x, 1.0);
  EXPECT_DOUBLE_EQ(q.y, 2.0);
  EXPECT_TRUE(std::isinf(ApplyHomography(P, {-2, 0}).x));
}

TEST(CornerError, TranslationGivesItsLength) {
  const cv::Matx33d I = cv::Matx33d::eye();
  const cv::Matx33d T(1, 0, 3, 0, 1, 4, 0, 0, 1);
  EXPECT_DOUBLE_EQ(CornerError(T, I, {640, 480}), 5.0);
  EXPECT_DOUBLE_EQ(CornerError(I, I, {640, 480}), 0.0);
  // Scale 2 about the origin: corners (0,0),(9,0),(9,9),(0,9) move by 0, 9, 9*sqrt2, 9.
  const cv::Matx33d S(2, 0, 0, 0, 2, 0, 0, 0, 1);
  EXPECT_NEAR(CornerError(S, I, {10, 10}), (0 + 9 + 9 * std::sqrt(2.0) + 9) / 4, 1e-12);
  EXPECT_THROW(CornerError(S, I, {0, 10}), std::invalid_argument);
}

TEST(EstimateHomography, RecoversTruthWithOutliers) {
  const cv::Matx33d truth(0.9, 0.1, 20, -0.05, 1.1, 5, 1e-4, -2e-4, 1);
  Rng rng(3);
  std::vector<cv::Point2f> from, to;
  for (int i = 0; i < 200; ++i) {
    const cv::Point2d p(rng.Uniform(0, 640), rng.Uniform(0, 480));
    cv::Point2d q = ApplyHomography(truth, p);
    if (i % 4 == 0) q = {rng.Uniform(0, 640), rng.Uniform(0, 480)};  // 25 % outliers
    from.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    to.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
  }
  for (const char* name : {"ransac", "usac", "magsac"}) {
    HomographyOptions options;
    options.method = ParseRobustMethod(name);
    const HomographyEstimate est = EstimateHomography(from, to, options);
    ASSERT_TRUE(est.ok) << name;
    EXPECT_LT(CornerError(est.H, truth, {640, 480}), 0.05) << name;
    EXPECT_GE(est.num_inliers, 148) << name;
    EXPECT_LE(est.num_inliers, 160) << name;
    for (int i = 0; i < 200; i += 4) EXPECT_EQ(est.inliers[i], 0) << name << " outlier " << i;
  }
}

TEST(EstimateHomography, TooFewPointsIsAStatusAndMismatchIsAnError) {
  const std::vector<cv::Point2f> three = {{0, 0}, {1, 0}, {0, 1}};
  const HomographyEstimate est = EstimateHomography(three, three);
  EXPECT_FALSE(est.ok);
  EXPECT_EQ(est.inliers.size(), 3u);
  EXPECT_TRUE(EstimateHomography({}, {}).inliers.empty());
  const std::vector<cv::Point2f> four = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  EXPECT_THROW(EstimateHomography(three, four), std::invalid_argument);
  EXPECT_THROW(ParseRobustMethod("lmeds"), std::invalid_argument);
}

}  // namespace
}  // namespace lowvis
