#include "lowvis/eval/vpr_metrics.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {

SimilarityMatrix Make(int q, int r, std::vector<double> v) { return {q, r, std::move(v)}; }

// q0 -> ref 0 correct (0.9), q1 -> ref 2 wrong (0.8), q2 -> ref 2 correct (0.7).
SimilarityMatrix Three() { return Make(3, 3, {0.9, 0.1, 0.2, 0.3, 0.4, 0.8, 0.1, 0.2, 0.7}); }
const PlaceGroundTruth kThreeTruth = {{0}, {1}, {2}};

TEST(PlaceMetrics, HandComputedThreeByThree) {
  const PlaceMetrics m = ComputePlaceMetrics(Three(), kThreeTruth);
  EXPECT_NEAR(m.recall_at_1, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(RecallAtN(Three(), kThreeTruth, 2), 1.0, 1e-12);
  EXPECT_NEAR(m.recall_at_5, 1.0, 1e-12);
  // VPR-Bench: P = [2/3, 1/2, 1, 1], R = [1, 1/2, 1/2, 0].
  EXPECT_NEAR(m.auc_pr_vprbench, 0.5 * (2.0 / 3.0 + 0.5) / 2 + 0.5, 1e-12);
  EXPECT_NEAR(m.r_at_100p_vprbench, 0.5, 1e-12);
  EXPECT_NEAR(m.extended_precision, 0.75, 1e-12);
  // Tutorial single (GTP = 3): (0,1) (1/3,1) .. (1/3,1/2) .. (2/3,2/3).
  const double single = 1.0 / 3.0 + (1.0 / 3.0) * (0.5 + 2.0 / 3.0) / 2;
  EXPECT_NEAR(m.auc_pr_tutorial_single, single, 1e-12);
  EXPECT_NEAR(m.r_at_100p_tutorial_single, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.auc_pr_exact_single, single, 1e-12);
}

TEST(PlaceMetrics, TutorialMultiExactCurve) {
  const PrCurve c = TutorialPrCurve(Three(), kThreeTruth, TutorialMatching::kMulti, 0);
  // Distinct thresholds .9 .8 .7 .4 .3 .2 .1 after the (0, 1) start.
  const std::vector<double> p = {1, 1, 0.5, 2.0 / 3.0, 0.75, 0.6, 3.0 / 7.0, 1.0 / 3.0};
  const std::vector<double> r = {0, 1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 1, 1, 1, 1};
  ASSERT_EQ(c.precision.size(), p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(c.precision[i], p[i], 1e-12) << i;
    EXPECT_NEAR(c.recall[i], r[i], 1e-12) << i;
  }
  EXPECT_NEAR(AucTrapezoid(c.recall, c.precision),
              1.0 / 3.0 + (1.0 / 3.0) * (0.5 + 2.0 / 3.0) / 2 + (1.0 / 3.0) * (2.0 / 3.0 + 0.75) / 2, 1e-12);
  EXPECT_NEAR(RecallAt100Precision(c), 1.0 / 3.0, 1e-12);
}

TEST(PlaceMetrics, WrongMostConfidentDecisionZeroesExtendedPrecision) {
  // 5x5: the most confident top-1 decision (q4, 0.99) is wrong.
  SimilarityMatrix S = Make(5, 5, std::vector<double>(25, 0.0));
  auto set = [&](int q, int r, double v) { S.values[q * 5 + r] = v; };
  for (int q = 0; q < 4; ++q) set(q, q, 0.5 + 0.1 * q);
  set(4, 0, 0.99);
  const PlaceGroundTruth gt = {{0}, {1}, {2}, {3}, {4}};
  const PlaceMetrics m = ComputePlaceMetrics(S, gt);
  EXPECT_NEAR(m.recall_at_1, 0.8, 1e-12);
  EXPECT_DOUBLE_EQ(m.extended_precision, 0.0);
  EXPECT_DOUBLE_EQ(m.r_at_100p_vprbench, 0.0);
  EXPECT_DOUBLE_EQ(m.r_at_100p_tutorial_single, 0.0);
  // Ties rank the lower index first: q4's true ref 4 (score 0) ties refs 1..3 and comes after them.
  EXPECT_NEAR(RecallAtN(S, gt, 4), 0.8, 1e-12);
  EXPECT_NEAR(RecallAtN(S, gt, 5), 1.0, 1e-12);
}

TEST(PlaceMetrics, BadInputsAreClearErrors) {
  EXPECT_THROW(ComputePlaceMetrics(Make(2, 2, {1, 2, 3}), {{0}, {1}}), std::invalid_argument);
  EXPECT_THROW(ComputePlaceMetrics(Three(), {{0}, {1}}), std::invalid_argument);
  EXPECT_THROW(ComputePlaceMetrics(Three(), {{0}, {1}, {3}}), std::invalid_argument);
  EXPECT_THROW(RecallAtN(Three(), kThreeTruth, 0), std::invalid_argument);
  const PlaceMetrics empty = ComputePlaceMetrics(Make(0, 0, {}), {});
  EXPECT_DOUBLE_EQ(empty.recall_at_1, 0.0);
}

TEST(PlaceCsv, ReadsAndRejectsCorruptFiles) {
  const std::string dir = ::testing::TempDir();
  const std::string s = dir + "/lowvis_s.csv", g = dir + "/lowvis_g.csv";
  std::ofstream(s) << "# header\n0.9,0.1\n0.2,0.8\n";
  std::ofstream(g) << "# q,refs\n1,1 0\n0,0\n";
  const SimilarityMatrix S = ReadSimilarityCsv(s);
  EXPECT_EQ(S.queries, 2);
  EXPECT_EQ(S.references, 2);
  EXPECT_DOUBLE_EQ(S.at(1, 1), 0.8);
  const PlaceGroundTruth gt = ReadPlaceGroundTruthCsv(g);
  EXPECT_EQ(gt[1], (std::vector<int>{1, 0}));
  std::ofstream(s) << "0.9,0.1\n0.2\n";
  EXPECT_THROW(ReadSimilarityCsv(s), IoError);
  std::ofstream(s) << "0.9,abc\n";
  EXPECT_THROW(ReadSimilarityCsv(s), IoError);
  std::ofstream(g) << "0,0\n0,1\n";
  EXPECT_THROW(ReadPlaceGroundTruthCsv(g), IoError);
  try {
    ReadSimilarityCsv(dir + "/missing.csv");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.csv"), std::string::npos);
  }
}

}  // namespace
}  // namespace lowvis
