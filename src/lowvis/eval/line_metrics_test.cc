// Unit tests of the line detection and repeatability metrics (hand-computed cases).
#include "lowvis/eval/line_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace lowvis {
namespace {

Segment Seg(double x0, double y0, double x1, double y1) {
  Segment s;
  s.x0 = static_cast<float>(x0);
  s.y0 = static_cast<float>(y0);
  s.x1 = static_cast<float>(x1);
  s.y1 = static_cast<float>(y1);
  return s;
}

// A segment of length 100 centred at (50, 0), rotated by `deg`.
Segment Rotated(double deg) {
  const double c = std::cos(deg * CV_PI / 180), s = std::sin(deg * CV_PI / 180);
  return Seg(50 - 50 * c, -50 * s, 50 + 50 * c, 50 * s);
}

TEST(ScoreLineDetection, ExactMatchScoresOne) {
  const std::vector<Segment> gt = {Seg(0, 0, 100, 0), Seg(10, 10, 10, 60)};
  const LineDetectionScores s = ScoreLineDetection(gt, gt);
  EXPECT_DOUBLE_EQ(s.precision, 1);
  EXPECT_DOUBLE_EQ(s.recall, 1);
  EXPECT_DOUBLE_EQ(s.f_score, 1);
  EXPECT_DOUBLE_EQ(s.iou, 1);
  EXPECT_NEAR(s.gt_length, 150, 1e-9);
  EXPECT_NEAR(s.detected_length, 150, 1e-9);
}

TEST(ScoreLineDetection, ReversedDirectionStillMatches) {
  const LineDetectionScores s = ScoreLineDetection({Seg(100, 0, 0, 0)}, {Seg(0, 0, 100, 0)});
  EXPECT_DOUBLE_EQ(s.recall, 1);
  EXPECT_DOUBLE_EQ(s.precision, 1);
}

TEST(ScoreLineDetection, OffsetByTwoPixelsIsNoMatch) {
  const LineDetectionScores s = ScoreLineDetection({Seg(0, 2, 100, 2)}, {Seg(0, 0, 100, 0)});
  EXPECT_DOUBLE_EQ(s.recall, 0);
  EXPECT_DOUBLE_EQ(s.precision, 0);
  EXPECT_DOUBLE_EQ(s.f_score, 0);
  EXPECT_DOUBLE_EQ(s.iou, 0);
}

TEST(ScoreLineDetection, OffsetWithinOnePixelMatches) {
  const LineDetectionScores s = ScoreLineDetection({Seg(0, 0.9, 100, 0.9)}, {Seg(0, 0, 100, 0)});
  EXPECT_DOUBLE_EQ(s.recall, 1);
  EXPECT_NEAR(s.precision, 1, 1e-12);
}

TEST(ScoreLineDetection, HalfCoveredGtIsNotTruePositive) {
  // Detection covers [0, 50] of a 100 px GT: c_g = 50 < 75. All of d is covered.
  const LineDetectionScores s = ScoreLineDetection({Seg(0, 0, 50, 0)}, {Seg(0, 0, 100, 0)});
  EXPECT_DOUBLE_EQ(s.recall, 0);
  EXPECT_DOUBLE_EQ(s.precision, 1);
  EXPECT_DOUBLE_EQ(s.f_score, 0);
  EXPECT_DOUBLE_EQ(s.iou, 0);  // TP 0, FP 0, FN 100
}

TEST(ScoreLineDetection, TwoPartialDetectionsCoverByUnion) {
  const std::vector<Segment> gt = {Seg(0, 0, 100, 0)};
  // Each alone covers 40 %: not enough.
  EXPECT_DOUBLE_EQ(ScoreLineDetection({Seg(0, 0, 40, 0)}, gt).recall, 0);
  EXPECT_DOUBLE_EQ(ScoreLineDetection({Seg(38, 0, 78, 0)}, gt).recall, 0);
  // Together: union [0, 78] = 78 % >= 75 %.
  const LineDetectionScores s = ScoreLineDetection({Seg(0, 0, 40, 0), Seg(38, 0, 78, 0)}, gt);
  EXPECT_DOUBLE_EQ(s.recall, 1);
  EXPECT_DOUBLE_EQ(s.precision, 1);
  EXPECT_DOUBLE_EQ(s.iou, 1);
}

TEST(ScoreLineDetection, OverlappingDetectionsDoNotCountTwice) {
  // Two copies of [0, 40] give union 40, not 80.
  const LineDetectionScores s =
      ScoreLineDetection({Seg(0, 0, 40, 0), Seg(0, 0.5, 40, 0.5)}, {Seg(0, 0, 100, 0)});
  EXPECT_DOUBLE_EQ(s.recall, 0);
}

TEST(ScoreLineDetection, AngleAboveThresholdIsNotCandidate) {
  const std::vector<Segment> gt = {Seg(0, 0, 100, 0)};
  const LineDetectionScores six = ScoreLineDetection({Rotated(6)}, gt);
  EXPECT_DOUBLE_EQ(six.recall, 0);
  EXPECT_DOUBLE_EQ(six.precision, 0);
  // At 4 degrees it is a candidate: g covered by [50-50c, 50+50c] clipped to
  // [0, 100] (all of it); d covered by g's projection onto d: length 100 cos 4.
  const LineDetectionScores four = ScoreLineDetection({Rotated(4)}, gt);
  EXPECT_DOUBLE_EQ(four.recall, 1);
  EXPECT_NEAR(four.precision, std::cos(4 * CV_PI / 180), 1e-6);
}

TEST(ScoreLineDetection, MixedCaseByHand) {
  // g1 100 px matched by a 90 px detection 0.5 px away (TP); g2 100 px missed;
  // d2 50 px far from everything (FP).
  const std::vector<Segment> gt = {Seg(0, 0, 100, 0), Seg(0, 50, 0, 150)};
  const std::vector<Segment> det = {Seg(0, 0.5, 90, 0.5), Seg(200, 200, 250, 200)};
  const LineDetectionScores s = ScoreLineDetection(det, gt);
  const double p = 90.0 / 140.0, r = 0.5;
  EXPECT_NEAR(s.precision, p, 1e-6);
  EXPECT_NEAR(s.recall, r, 1e-12);
  EXPECT_NEAR(s.f_score, 2 * p * r / (p + r), 1e-6);
  EXPECT_NEAR(s.iou, 100.0 / (100.0 + 50.0 + 100.0), 1e-6);  // TP / (TP + FP + FN)
}

TEST(ScoreLineDetection, DetectionLongerThanGtIsPartlyFalsePositive) {
  // d [0, 200] on g [0, 100]: g fully covered; d covered over 100 of 200 px.
  const LineDetectionScores s = ScoreLineDetection({Seg(0, 0, 200, 0)}, {Seg(0, 0, 100, 0)});
  EXPECT_DOUBLE_EQ(s.recall, 1);
  EXPECT_DOUBLE_EQ(s.precision, 0.5);
  EXPECT_DOUBLE_EQ(s.iou, 0.5);  // 100 / (100 + 100 + 0)
}

TEST(ScoreLineDetection, EmptyInputsAndZeroLength) {
  const std::vector<Segment> gt = {Seg(0, 0, 100, 0)};
  const LineDetectionScores no_det = ScoreLineDetection({}, gt);
  EXPECT_DOUBLE_EQ(no_det.precision, 0);
  EXPECT_DOUBLE_EQ(no_det.recall, 0);
  const LineDetectionScores no_gt = ScoreLineDetection(gt, {});
  EXPECT_DOUBLE_EQ(no_gt.recall, 0);
  EXPECT_DOUBLE_EQ(no_gt.precision, 0);
  EXPECT_DOUBLE_EQ(no_gt.iou, 0);
  // A zero-length detection adds nothing.
  const LineDetectionScores zero = ScoreLineDetection({gt[0], Seg(5, 5, 5, 5)}, gt);
  EXPECT_DOUBLE_EQ(zero.precision, 1);
  EXPECT_NEAR(zero.detected_length, 100, 1e-9);
}

TEST(ScoreLineDetection, RejectsBadOptions) {
  LineMatchOptions o;
  o.min_coverage = 1.5;
  EXPECT_THROW(ScoreLineDetection({}, {}, o), std::invalid_argument);
}

TEST(MeanScores, AveragesPerImageValues) {
  LineDetectionScores a, b;
  a.precision = 1;
  a.recall = 0;
  a.f_score = 0;
  b.precision = 0.5;
  b.recall = 0.5;
  b.f_score = 0.5;
  const LineDetectionScores m = MeanScores({a, b});
  EXPECT_DOUBLE_EQ(m.precision, 0.75);
  EXPECT_DOUBLE_EQ(m.recall, 0.25);
  EXPECT_DOUBLE_EQ(m.f_score, 0.25);  // mean of F, not F of the means
  EXPECT_DOUBLE_EQ(MeanScores({}).precision, 0);
}

TEST(WarpSegment, IdentityTranslationAndScaling) {
  const Segment s = Seg(1, 2, 3, 4);
  const std::optional<Segment> id = WarpSegment(s, cv::Matx33d::eye());
  ASSERT_TRUE(id);
  EXPECT_FLOAT_EQ(id->x0, 1);
  EXPECT_FLOAT_EQ(id->y1, 4);
  const std::optional<Segment> t = WarpSegment(s, cv::Matx33d(1, 0, 5, 0, 1, -3, 0, 0, 1));
  ASSERT_TRUE(t);
  EXPECT_FLOAT_EQ(t->x0, 6);
  EXPECT_FLOAT_EQ(t->y0, -1);
  EXPECT_FLOAT_EQ(t->x1, 8);
  EXPECT_FLOAT_EQ(t->y1, 1);
  // Scaling by 2 with w = 2 everywhere is the identity; diag(2, 2, 1) doubles.
  const std::optional<Segment> k = WarpSegment(s, cv::Matx33d(2, 0, 0, 0, 2, 0, 0, 0, 1));
  ASSERT_TRUE(k);
  EXPECT_FLOAT_EQ(k->x1, 6);
  EXPECT_FLOAT_EQ(k->y1, 8);
  const std::optional<Segment> w = WarpSegment(s, cv::Matx33d(2, 0, 0, 0, 2, 0, 0, 0, 2));
  ASSERT_TRUE(w);
  EXPECT_FLOAT_EQ(w->x1, 3);
}

TEST(WarpSegment, CrossingLineAtInfinityIsInvalid) {
  // w = x - 50 changes sign along the segment from x = 0 to x = 100.
  const cv::Matx33d h(1, 0, 0, 0, 1, 0, 1, 0, -50);
  EXPECT_FALSE(WarpSegment(Seg(0, 0, 100, 0), h));
  EXPECT_TRUE(WarpSegment(Seg(60, 0, 100, 0), h));
}

TEST(ClipSegmentToRect, ClipsToPixelCentreRectangle) {
  Segment s = Seg(-10, 5, 20, 5);
  ASSERT_TRUE(ClipSegmentToRect(&s, cv::Size(10, 10)));
  EXPECT_FLOAT_EQ(s.x0, 0);
  EXPECT_FLOAT_EQ(s.x1, 9);
  EXPECT_FLOAT_EQ(s.y0, 5);
  Segment d = Seg(-5, -5, 15, 15);  // diagonal through the square
  ASSERT_TRUE(ClipSegmentToRect(&d, cv::Size(10, 10)));
  EXPECT_FLOAT_EQ(d.x0, 0);
  EXPECT_FLOAT_EQ(d.y0, 0);
  EXPECT_FLOAT_EQ(d.x1, 9);
  EXPECT_FLOAT_EQ(d.y1, 9);
  Segment inside = Seg(2, 3, 4, 5);
  ASSERT_TRUE(ClipSegmentToRect(&inside, cv::Size(10, 10)));
  EXPECT_FLOAT_EQ(inside.x1, 4);
  Segment outside = Seg(-5, 20, 30, 20);
  EXPECT_FALSE(ClipSegmentToRect(&outside, cv::Size(10, 10)));
  EXPECT_FLOAT_EQ(outside.x0, -5);  // unchanged
  EXPECT_THROW(ClipSegmentToRect(&inside, cv::Size(0, 10)), std::invalid_argument);
}

TEST(StructuralDistance, UsesBestEndpointPairing) {
  EXPECT_DOUBLE_EQ(StructuralDistance(Seg(0, 0, 10, 0), Seg(10, 0, 0, 0)), 0);
  EXPECT_DOUBLE_EQ(StructuralDistance(Seg(0, 0, 10, 0), Seg(0, 3, 10, 4)), 3.5);
}

TEST(OrthogonalDistance, RequiresOverlap) {
  EXPECT_DOUBLE_EQ(OrthogonalDistance(Seg(0, 0, 10, 0), Seg(2, 2, 8, 2)), 2);
  // Collinear but disjoint: no overlap.
  EXPECT_TRUE(std::isinf(OrthogonalDistance(Seg(0, 0, 10, 0), Seg(20, 0, 30, 0))));
  // Overlap of 4 px of a 10 px shorter segment (< 50 %).
  EXPECT_TRUE(std::isinf(OrthogonalDistance(Seg(0, 0, 10, 0), Seg(6, 1, 16, 1))));
  EXPECT_DOUBLE_EQ(OrthogonalDistance(Seg(0, 0, 10, 0), Seg(4, 1, 14, 1)), 1);
}

std::vector<Segment> Horizontals(double dy) {
  return {Seg(10, 20 + dy, 90, 20 + dy), Seg(10, 50 + dy, 90, 50 + dy), Seg(10, 80 + dy, 90, 80 + dy)};
}

TEST(LineRepeatability, IdenticalSetsUnderIdentity) {
  const cv::Size size(100, 100);
  const RepeatabilityScores r =
      LineRepeatability(Horizontals(0), size, Horizontals(0), size, cv::Matx33d::eye());
  ASSERT_EQ(r.epsilons.size(), 2u);
  EXPECT_EQ(r.n1_visible, 3);
  EXPECT_EQ(r.n2_visible, 3);
  for (size_t e = 0; e < 2; ++e) {
    EXPECT_DOUBLE_EQ(r.repeatability_structural[e], 1);
    EXPECT_DOUBLE_EQ(r.localization_error_structural[e], 0);
    EXPECT_DOUBLE_EQ(r.repeatability_orthogonal[e], 1);
    EXPECT_DOUBLE_EQ(r.localization_error_orthogonal[e], 0);
    EXPECT_EQ(r.num_repeated_structural[e], 6);
  }
}

TEST(LineRepeatability, ShiftedByFourPixels) {
  const cv::Size size(100, 100);
  const RepeatabilityScores r =
      LineRepeatability(Horizontals(0), size, Horizontals(4), size, cv::Matx33d::eye());
  // epsilons {3, 5}
  EXPECT_DOUBLE_EQ(r.repeatability_structural[0], 0);
  EXPECT_DOUBLE_EQ(r.localization_error_structural[0], 0);
  EXPECT_DOUBLE_EQ(r.repeatability_structural[1], 1);
  EXPECT_NEAR(r.localization_error_structural[1], 4, 1e-6);
  EXPECT_DOUBLE_EQ(r.repeatability_orthogonal[0], 0);
  EXPECT_DOUBLE_EQ(r.repeatability_orthogonal[1], 1);
  EXPECT_NEAR(r.localization_error_orthogonal[1], 4, 1e-6);
}

TEST(LineRepeatability, ShiftAlongLineKeepsOrthogonalDistanceZero) {
  const cv::Size size(100, 100);
  const RepeatabilityScores r =
      LineRepeatability({Seg(10, 20, 60, 20)}, size, {Seg(14, 20, 64, 20)}, size, cv::Matx33d::eye());
  EXPECT_DOUBLE_EQ(r.repeatability_structural[0], 0);
  EXPECT_DOUBLE_EQ(r.repeatability_structural[1], 1);
  EXPECT_DOUBLE_EQ(r.repeatability_orthogonal[0], 1);
  EXPECT_NEAR(r.localization_error_orthogonal[0], 0, 1e-9);
}

TEST(LineRepeatability, LinesOutOfViewAreNotCounted) {
  const cv::Size size(100, 100);
  const cv::Matx33d h(1, 0, 50, 0, 1, 0, 0, 0, 1);  // x2 = x1 + 50
  const std::vector<Segment> s1 = {
      Seg(10, 20, 40, 20),  // -> 60..90: visible, matched
      Seg(60, 50, 90, 50),  // -> 110..140: out of view
      Seg(40, 80, 70, 80),  // -> 90..120: 9 of 30 px visible (< 50 %)
      Seg(30, 70, 60, 70),  // -> 80..110: 19 of 30 px visible, unmatched
  };
  const std::vector<Segment> s2 = {
      Seg(60, 20, 90, 20),  // -> 10..40: visible, matched
      Seg(5, 40, 30, 40),   // -> -45..-20: out of view
  };
  const RepeatabilityScores r = LineRepeatability(s1, size, s2, size, h);
  EXPECT_EQ(r.n1_visible, 2);
  EXPECT_EQ(r.n2_visible, 1);
  EXPECT_NEAR(r.repeatability_structural[1], 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.localization_error_structural[1], 0, 1e-6);
}

TEST(LineRepeatability, ComparesBothSetsClippedToTheCommonArea) {
  const cv::Size size(100, 100);
  const cv::Matx33d h(1, 0, -50, 0, 1, 0, 0, 0, 1);  // x2 = x1 - 50
  // s1 spans image 1's part of the common area; s2 is the same line seen
  // whole in image 2, half of it outside image 1.
  const std::vector<Segment> s1 = {Seg(50, 50, 99, 50)};  // -> 0..49 in image 2
  const std::vector<Segment> s2 = {Seg(0, 50, 90, 50)};   // -> 50..140, clipped to 50..99
  const RepeatabilityScores r = LineRepeatability(s1, size, s2, size, h);
  EXPECT_EQ(r.n1_visible, 1);
  EXPECT_EQ(r.n2_visible, 1);
  // Compared with s2 clipped to 0..49 (not with the whole 0..90, at a
  // structural distance of 20.5), s1 repeats at distance 0; so does s2.
  EXPECT_DOUBLE_EQ(r.repeatability_structural[0], 1);
  EXPECT_NEAR(r.localization_error_structural[0], 0, 1e-6);
  EXPECT_DOUBLE_EQ(r.repeatability_orthogonal[0], 1);
  EXPECT_NEAR(r.repeatability_length[0], 1, 1e-6);
}

TEST(LineRepeatability, EmptySetsGiveZeros) {
  const cv::Size size(100, 100);
  const RepeatabilityScores r = LineRepeatability({}, size, {}, size, cv::Matx33d::eye());
  EXPECT_EQ(r.n1_visible + r.n2_visible, 0);
  for (size_t e = 0; e < 2; ++e) {
    EXPECT_EQ(r.repeatability_structural[e], 0);
    EXPECT_EQ(r.localization_error_structural[e], 0);
    EXPECT_EQ(r.repeatability_orthogonal[e], 0);
    EXPECT_EQ(r.localization_error_orthogonal[e], 0);
  }
  const RepeatabilityScores one = LineRepeatability(Horizontals(0), size, {}, size, cv::Matx33d::eye());
  EXPECT_EQ(one.n1_visible, 3);
  EXPECT_EQ(one.repeatability_structural[0], 0);
  EXPECT_EQ(one.localization_error_structural[0], 0);
}

TEST(LineRepeatability, RejectsSingularHomography) {
  const cv::Size size(100, 100);
  EXPECT_THROW(LineRepeatability({}, size, {}, size, cv::Matx33d::zeros()), std::invalid_argument);
}

TEST(MeanRepeatability, AveragesRepAndLeOverPairsWithMatches) {
  const cv::Size size(100, 100);
  const RepeatabilityScores a =
      LineRepeatability(Horizontals(0), size, Horizontals(4), size, cv::Matx33d::eye());
  const RepeatabilityScores b =
      LineRepeatability(Horizontals(0), size, Horizontals(0), size, cv::Matx33d::eye());
  const RepeatabilityScores m = MeanRepeatability({a, b});
  EXPECT_DOUBLE_EQ(m.repeatability_structural[0], 0.5);      // (0 + 1) / 2
  EXPECT_DOUBLE_EQ(m.localization_error_structural[0], 0);   // only b has matches at 3
  EXPECT_NEAR(m.localization_error_structural[1], 2, 1e-6);  // (4 + 0) / 2
  EXPECT_EQ(m.n1_visible, 6);
  RepeatabilityScores other = b;
  other.epsilons = {1};
  EXPECT_THROW(MeanRepeatability({a, other}), std::invalid_argument);
}

}  // namespace
}  // namespace lowvis
