// The place-recognition targets of issue 6 on the real datasets (skipped
// where they are absent).
#include "lowvis/eval/place_runs.h"

#include <gtest/gtest.h>

#include "lowvis/eval/data.h"
#include "lowvis/eval/vpr_metrics.h"
#include "lowvis/place/sequence_matching.h"

namespace lowvis {
namespace {

TEST(PlaceTargets, CorridorHogGistAndLocalFeatureMethods) {
  const auto dir = FindDataset("vprbench_corridor");
  if (!dir) GTEST_SKIP() << DataRoot() << "/vprbench_corridor is absent (set LOWVIS_DATA)";
  const PlaceDataset data = LoadVprBenchLayout(*dir);
  PlaceRunOptions o;
  o.scaling_sizes = {};
  // VPR-Bench's released HOG result: 53/111 queries, within +-2.
  const PlaceRun hog = RunPlaceMethod("hog", data, o);
  const double hog_r1 = RecallAtN(hog.S, data.ground_truth, 1) * 111;
  EXPECT_GE(hog_r1, 51 - 1e-9);
  EXPECT_LE(hog_r1, 55 + 1e-9);
  // Gist 4 scales x 8 orientations: an independent implementation has 0.60.
  EXPECT_GE(RecallAtN(RunPlaceMethod("gist-4x8", data, o).S, data.ground_truth, 1), 0.60);
  // The local-feature methods with a trained vocabulary and the repository
  // are far above chance (5 / 111).
  o.vocabulary = std::string(LOWVIS_SOURCE_DIR) + "/data/vocabulary/orb.lvvoc";
  EXPECT_GT(RecallAtN(RunPlaceMethod("bow-orb", data, o).S, data.ground_truth, 1), 0.3);
  EXPECT_GT(RecallAtN(RunPlaceMethod("gfr-orb", data, o).S, data.ground_truth, 1), 0.3);
}

TEST(PlaceTargets, NordlandHogSingleFrameAndSequence) {
  const auto dir = FindDataset("nordland_64x32");
  if (!dir) GTEST_SKIP() << DataRoot() << "/nordland_64x32 is absent (set LOWVIS_DATA)";
  const PlaceDataset data = LoadSameNameLayout(*dir, "winter", "summer", 0);
  PlaceRunOptions o;
  o.scaling_sizes = {};
  const PlaceRun hog = RunPlaceMethod("hog-128x64", data, o);
  EXPECT_GE(RecallAtN(hog.S, data.ground_truth, 1), 0.55);
  SequenceMatchingOptions seq;
  seq.length = 10;
  seq.min_velocity = seq.max_velocity = 1;
  seq.velocity_steps = 1;
  EXPECT_GE(RecallAtN(SequenceMatch(hog.S, seq), data.ground_truth, 1), 0.87);
}

}  // namespace
}  // namespace lowvis
