// The place metrics reproduce ../shared/data/vprbench_scores/expected_metrics.md
// (VPR-Bench's released similarity scores) to 1e-4 for every method listed.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "lowvis/eval/data_testing.h"
#include "lowvis/eval/vpr_metrics.h"

namespace lowvis {
namespace {
namespace fs = std::filesystem;

std::vector<std::string> SplitRow(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, '|')) {
    const size_t a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
    cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
  }
  return cells;  // cells[0] is empty (leading '|')
}

TEST(PlaceMetricsGolden, ReproduceVprBenchExpectedMetrics) {
  LOWVIS_DATASET_OR_SKIP(dir, "vprbench_scores");
  const std::string table = dir + "/expected_metrics.md";
  std::ifstream in(table);
  ASSERT_TRUE(in) << table;
  std::string line;
  int checked = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> c = SplitRow(line);
    if (c.size() < 14 || c[1] == "dataset" || c[1].rfind("---", 0) == 0) continue;
    const std::string scores = dir + "/" + c[1] + "_" + c[2] + "_scores.csv";
    const std::string truth = dir + "/" + c[1] + "_groundtruth.csv";
    ASSERT_TRUE(fs::exists(scores)) << scores;
    const SimilarityMatrix S = ReadSimilarityCsv(scores);
    const PlaceGroundTruth gt = ReadPlaceGroundTruthCsv(truth);
    const PlaceMetrics m = ComputePlaceMetrics(S, gt);
    const double got[] = {m.recall_at_1, m.recall_at_5, m.recall_at_10, m.recall_at_20,
                          m.auc_pr_vprbench, m.extended_precision, m.r_at_100p_vprbench,
                          m.auc_pr_tutorial_single, m.r_at_100p_tutorial_single,
                          m.auc_pr_tutorial_multi, m.r_at_100p_tutorial_multi};
    const char* names[] = {"R@1", "R@5", "R@10", "R@20", "AUC VPR-Bench", "EP", "R@100P VPR-Bench",
                           "AUC tutorial single", "R@100P tutorial single", "AUC tutorial multi",
                           "R@100P tutorial multi"};
    for (int k = 0; k < 11; ++k) {
      EXPECT_NEAR(got[k], std::stod(c[3 + k]), 1e-4 + 1e-9) << c[1] << " " << c[2] << " " << names[k];
    }
    ++checked;
  }
  EXPECT_EQ(checked, 14) << "rows of " << table;
}

}  // namespace
}  // namespace lowvis
