#include "lowvis/eval/matching_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace lowvis {
namespace {

cv::KeyPoint Kp(float x, float y) { return cv::KeyPoint(x, y, 7.f); }

TEST(MatchReprojectionErrors, HandComputed) {
  const cv::Matx33d T(1, 0, 10, 0, 1, 0, 0, 0, 1);  // x + 10
  const std::vector<cv::KeyPoint> a = {Kp(0, 0), Kp(5, 5)};
  const std::vector<cv::KeyPoint> b = {Kp(13, 4), Kp(15, 5)};
  const std::vector<double> e = MatchReprojectionErrors(a, b, {{0, 0, 1.f}, {1, 1, 2.f}, {1, 0, 3.f}}, T);
  ASSERT_EQ(e.size(), 3u);
  EXPECT_DOUBLE_EQ(e[0], 5.0);  // (10,0) vs (13,4)
  EXPECT_DOUBLE_EQ(e[1], 0.0);
  EXPECT_DOUBLE_EQ(e[2], std::hypot(2.0, 1.0));
  EXPECT_THROW(MatchReprojectionErrors(a, b, {{2, 0, 1.f}}, T), std::invalid_argument);
  EXPECT_THROW(MatchReprojectionErrors(a, b, {{0, -1, 1.f}}, T), std::invalid_argument);
}

TEST(CountCovisible, CountsBothDirectionsAndTakesTheMinimum) {
  const cv::Matx33d T(1, 0, 50, 0, 1, 0, 0, 0, 1);  // image 2 sees image 1 shifted right by 50
  // Image 1 100x100: points at x = 10 and 40 land at 60 and 90 (inside), x = 60 -> 110 (outside).
  const std::vector<cv::KeyPoint> a = {Kp(10, 10), Kp(40, 10), Kp(60, 10)};
  // Image 2: x = 60 -> 10 (inside image 1), x = 20 -> -30 (outside).
  const std::vector<cv::KeyPoint> b = {Kp(60, 10), Kp(20, 10)};
  EXPECT_EQ(CountCovisible(a, {100, 100}, b, {100, 100}, T), 1);
  EXPECT_EQ(CountCovisible(a, {100, 100}, {}, {100, 100}, T), 0);
}

TEST(CountCorrespondences, RadiusIsStrictAndCapped) {
  const cv::Matx33d I = cv::Matx33d::eye();
  const std::vector<cv::KeyPoint> a = {Kp(0, 0), Kp(10, 0), Kp(20, 0), Kp(100, 100)};
  const std::vector<cv::KeyPoint> b = {Kp(2.9f, 0), Kp(13, 0), Kp(21, 1)};
  EXPECT_EQ(CountCorrespondences(a, b, I, 3.0), 2);  // 0 -> 2.9 and 20 -> (21,1); 10 -> 13 is exactly 3
  const std::vector<cv::KeyPoint> one = {Kp(1, 0)};
  EXPECT_EQ(CountCorrespondences(a, one, I, 3.0), 1);  // capped at |kps2|
  EXPECT_EQ(CountCorrespondences({}, b, I, 3.0), 0);
  EXPECT_THROW(CountCorrespondences(a, b, I, 0.0), std::invalid_argument);
}

TEST(RankedMatchAp, HandComputed) {
  // Ranked by distance: c(0.1) w(0.2) c(0.3) -> precisions 1 and 2/3 at the hits.
  EXPECT_NEAR(RankedMatchAp({0.3f, 0.1f, 0.2f}, {1, 1, 0}, 2), (1.0 + 2.0 / 3.0) / 2.0, 1e-12);
  // Four positives exist but only two are retrieved: recall caps the area.
  EXPECT_NEAR(RankedMatchAp({0.3f, 0.1f, 0.2f}, {1, 1, 0}, 4), (1.0 + 2.0 / 3.0) / 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(RankedMatchAp({1.f, 2.f}, {1, 1}, 0), 1.0);  // positives clamped up
  EXPECT_DOUBLE_EQ(RankedMatchAp({1.f}, {0}, 5), 0.0);
  EXPECT_DOUBLE_EQ(RankedMatchAp({}, {}, 5), 0.0);
  // Ties keep the input order: w then c at equal distance -> precision 1/2.
  EXPECT_DOUBLE_EQ(RankedMatchAp({1.f, 1.f}, {0, 1}, 1), 0.5);
  EXPECT_THROW(RankedMatchAp({1.f}, {}, 1), std::invalid_argument);
}

TEST(EvaluatePairMatches, HandComputedPair) {
  const cv::Matx33d I = cv::Matx33d::eye();
  const std::vector<cv::KeyPoint> a = {Kp(10, 10), Kp(20, 20), Kp(30, 30), Kp(40, 40)};
  const std::vector<cv::KeyPoint> b = {Kp(10.5f, 10), Kp(22, 20), Kp(30, 36), Kp(80, 80)};
  // Errors 0.5, 2, 6, and 40 (a3 -> b3? no: a3 matched to b0 -> |(40,40)-(10.5,10)|).
  const std::vector<cv::DMatch> m = {{0, 0, 5.f}, {1, 1, 10.f}, {2, 2, 1.f}, {3, 0, 20.f}};
  MatchingMetricOptions options;
  const PairMatchingResult r = EvaluatePairMatches(a, {100, 100}, b, {100, 100}, m, I, options);
  EXPECT_EQ(r.matches, 4);
  EXPECT_EQ(r.correct, 2);
  EXPECT_EQ(r.covisible, 4);
  EXPECT_EQ(r.correspondences, 2);  // a0 and a1 have a keypoint within 3 px
  EXPECT_DOUBLE_EQ(r.mma[0], 0.25);  // < 1 px: only 0.5
  EXPECT_DOUBLE_EQ(r.mma[2], 0.5);   // < 3 px
  EXPECT_DOUBLE_EQ(r.mma[6], 0.75);  // < 7 px includes 6
  EXPECT_DOUBLE_EQ(r.matching_score, 0.5);
  // Ranked: m2 (wrong), m0 (correct, p=1/2), m1 (correct, p=2/3), m3 -> AP = (1/2 + 2/3) / 2.
  EXPECT_NEAR(r.ap, (0.5 + 2.0 / 3.0) / 2.0, 1e-12);
  const PairMatchingResult empty = EvaluatePairMatches({}, {100, 100}, b, {100, 100}, {}, I, options);
  EXPECT_EQ(empty.matches, 0);
  EXPECT_DOUBLE_EQ(empty.mma[9], 0.0);
}

TEST(SummarizeMatching, AveragesAndCountsHomographySuccess) {
  MatchingMetricOptions options;
  options.thresholds_px = {3};
  PairMatchingResult p1, p2;
  p1.mma = {1.0};
  p2.mma = {0.5};
  p1.corner_error_px = 0.5;
  p2.corner_error_px = std::numeric_limits<double>::infinity();
  p1.ms = 10;
  p2.ms = 30;
  p1.matching_score = 0.2;
  p2.matching_score = 0.4;
  const MatchingSummary s = SummarizeMatching({p1, p2}, options);
  EXPECT_EQ(s.pairs, 2);
  EXPECT_DOUBLE_EQ(s.mma[0], 0.75);
  EXPECT_DOUBLE_EQ(s.homography_acc[0], 0.5);
  EXPECT_DOUBLE_EQ(s.homography_acc[2], 0.5);
  EXPECT_DOUBLE_EQ(s.ms_per_image, 10.0);
  EXPECT_NEAR(s.matching_score, 0.3, 1e-12);
  EXPECT_EQ(SummarizeMatching({}, options).pairs, 0);
}

TEST(PairedBootstrapMargin, ConstantDifferenceHasAPointInterval) {
  const std::vector<double> a = {0.5, 0.7, 0.2, 0.9}, b = {0.4, 0.6, 0.1, 0.8};
  const MarginInterval m = PairedBootstrapMargin(a, b, 0.95, 500, 3);
  EXPECT_EQ(m.pairs, 4);
  EXPECT_NEAR(m.margin, 0.1, 1e-12);
  EXPECT_NEAR(m.lo, 0.1, 1e-12);
  EXPECT_NEAR(m.hi, 0.1, 1e-12);
}

// Differences of 0 and 1, ten each: a resampled mean is Binomial(20, 1/2) / 20,
// whose 2.5 % and 97.5 % quantiles are 6/20 and 14/20 (P(X <= 5) = 0.021,
// P(X <= 6) = 0.058, P(X <= 13) = 0.942, P(X <= 14) = 0.979), far enough from
// 0.025 and 0.975 that 20000 draws always find them.
TEST(PairedBootstrapMargin, BinaryDifferencesMatchTheBinomialQuantiles) {
  std::vector<double> a(20, 0.0), b(20, 0.0);
  for (int i = 0; i < 10; ++i) a[static_cast<size_t>(2 * i)] = 1.0;
  for (uint64_t seed : {1u, 2u, 3u}) {
    const MarginInterval m = PairedBootstrapMargin(a, b, 0.95, 20000, seed);
    EXPECT_DOUBLE_EQ(m.margin, 0.5);
    EXPECT_DOUBLE_EQ(m.lo, 0.30) << "seed " << seed;
    EXPECT_DOUBLE_EQ(m.hi, 0.70) << "seed " << seed;
  }
  // A narrower confidence gives a narrower interval; the same seed, the same one.
  const MarginInterval n50 = PairedBootstrapMargin(a, b, 0.5, 20000, 1);
  EXPECT_GT(n50.lo, 0.30);
  EXPECT_LT(n50.hi, 0.70);
  const MarginInterval again = PairedBootstrapMargin(a, b, 0.5, 20000, 1);
  EXPECT_EQ(again.lo, n50.lo);
  EXPECT_EQ(again.hi, n50.hi);
}

TEST(PairedBootstrapMargin, EmptyAndInvalidInput) {
  const MarginInterval e = PairedBootstrapMargin({}, {});
  EXPECT_EQ(e.pairs, 0);
  EXPECT_TRUE(std::isnan(e.margin));
  EXPECT_THROW(PairedBootstrapMargin({1.0}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(PairedBootstrapMargin({1.0}, {1.0}, 1.0), std::invalid_argument);
  EXPECT_THROW(PairedBootstrapMargin({1.0}, {1.0}, 0.95, 0), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(PairedBootstrapMargin({0.5, nan}, {0.1, 0.2}), std::invalid_argument);
  EXPECT_THROW(PairedBootstrapMargin({0.5, 0.4}, {0.1, std::numeric_limits<double>::infinity()}),
               std::invalid_argument);
}

}  // namespace
}  // namespace lowvis
