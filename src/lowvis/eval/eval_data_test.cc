// Tests on the real datasets under LOWVIS_DATA (label "data"); each test skips
// with the missing path when its dataset is absent (fails with
// LOWVIS_REQUIRE_DATA=1), and asserts the dataset's size.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lowvis/eval/data_testing.h"
#include "lowvis/eval/homography_io.h"
#include "lowvis/eval/line_runs.h"
#include "lowvis/eval/npy.h"
#include "lowvis/eval/place_datasets.h"
#include "lowvis/eval/yorkurban.h"

namespace lowvis {
namespace {

namespace fs = std::filesystem;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

class YorkUrbanData : public ::testing::Test {
 protected:
  void SetUp() override {
    LOWVIS_DATASET_OR_SKIP(dir, "yorkurban");
    dataset_ = LoadYorkUrban(dir);
    ASSERT_EQ(dataset_.images.size(), testing::kYorkUrbanImages) << dir;
  }
  YorkUrbanDataset dataset_;
};

TEST_F(YorkUrbanData, LoadsEveryImageWithSegmentsAndUnitVps) {
  EXPECT_NEAR(dataset_.camera.fx, 674.917975, 1e-6);
  EXPECT_NEAR(dataset_.camera.cx, 306.551305, 1e-6);
  for (const YorkUrbanImage& image : dataset_.images) {
    EXPECT_TRUE(fs::is_regular_file(image.image_path)) << image.image_path;
    EXPECT_GE(image.segments.size(), 1u) << image.name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(cv::norm(image.vp_directions[k]), 1, 1e-9) << image.name;
      EXPECT_NEAR(cv::norm(image.vp_orthogonal[k]), 1, 1e-9) << image.name;
    }
    // Labels may reach up to ~2 px beyond the pixel-centre bounds [0, 639] x
    // [0, 479] of the 640x480 images (e.g. y = -1.725 in the training split).
    for (const LabelledSegment& s : image.segments) {
      EXPECT_GE(s.vp, 0);
      EXPECT_LE(s.vp, 2);
      EXPECT_GE(std::min(s.segment.x0, s.segment.x1), -2.5f) << image.name;
      EXPECT_LE(std::max(s.segment.x0, s.segment.x1), 641.5f) << image.name;
      EXPECT_GE(std::min(s.segment.y0, s.segment.y1), -2.5f) << image.name;
      EXPECT_LE(std::max(s.segment.y0, s.segment.y1), 481.5f) << image.name;
    }
  }
}

TEST_F(YorkUrbanData, LabelledSegmentsPointAtTheirVanishingPoint) {
  std::vector<double> angles, long_angles;
  for (const YorkUrbanImage& image : dataset_.images) {
    for (const LabelledSegment& s : image.segments) {
      const cv::Vec3d vp = VpToImageHomogeneous(image.vp_directions[s.vp], dataset_.camera);
      const double angle = SegmentVpAngleDeg(s.segment, vp);
      angles.push_back(angle);
      if (s.segment.Length() >= 30) long_angles.push_back(angle);
    }
  }
  ASSERT_FALSE(angles.empty());
  ASSERT_FALSE(long_angles.empty());
  const double median = Median(angles);
  const double long_median = Median(long_angles);
  std::printf("YorkUrban: median segment-VP angle %.3f deg over %zu segments, %.3f deg over "
              "the %zu segments >= 30 px\n",
              median, angles.size(), long_median, long_angles.size());
  EXPECT_LT(median, 1.0);
  // Short segments have noisier directions; the README's 0.29 deg matches >= 30 px.
  EXPECT_LT(long_median, 0.5);
}

TEST_F(YorkUrbanData, HorizonIsFinite) {
  for (const YorkUrbanImage& image : dataset_.images) {
    for (bool orth : {false, true}) {
      const cv::Vec3d l = GroundTruthHorizon(image, dataset_.camera, orth);
      EXPECT_TRUE(std::isfinite(l[0]) && std::isfinite(l[1]) && std::isfinite(l[2])) << image.name;
      EXPECT_NEAR(std::hypot(l[0], l[1]), 1, 1e-9) << image.name;
      // The horizon of an upright camera is near-horizontal and crosses the
      // image column x = cx somewhere within a few image heights.
      EXPECT_GT(l[1], 0.5) << image.name;
      const double y_at_cx = -(l[0] * dataset_.camera.cx + l[2]) / l[1];
      EXPECT_LT(std::abs(y_at_cx - dataset_.camera.cy), 2000) << image.name;
    }
  }
}

TEST(OxfordGraf, HomographyTextEqualsOpenCvSample) {
  LOWVIS_DATASET_OR_SKIP(dir, "oxford_graf");
  const std::string xml = "/usr/share/doc/opencv-doc/examples/data/H1to3p.xml";
  LOWVIS_PATH_OR_SKIP(xml, "opencv-doc file", "apt install opencv-doc");
  const cv::Matx33d text = ReadHomography(dir + "/H1to3p");
  const cv::Matx33d sample = ReadHomography(xml);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(text.val[i], sample.val[i], 1e-6) << i;
}

TEST(OxfordGraf, AllHomographiesParse) {
  LOWVIS_DATASET_OR_SKIP(dir, "oxford_graf");
  for (int k = 2; k <= 6; ++k) {
    const cv::Matx33d h = ReadHomography(dir + "/H1to" + std::to_string(k) + "p");
    EXPECT_NEAR(h(2, 2), 1, 1e-6);
  }
  EXPECT_EQ(LoadOxfordPairs(dir).size(), testing::kGrafPairs);
}

// A file missing inside a present dataset fails: it is a broken copy, not an
// absent dataset.
TEST(HPatches, HomographiesParse) {
  LOWVIS_DATASET_OR_SKIP(dir, "hpatches_samples");
  for (const std::string seq : {"v_churchill", "v_wormhole"}) {
    for (int k = 2; k <= 6; ++k) {
      const std::string path = dir + "/imgs/" + seq + "/H_1_" + std::to_string(k);
      EXPECT_TRUE(fs::is_regular_file(path)) << "missing " << path;
      if (!fs::is_regular_file(path)) continue;
      const cv::Matx33d h = ReadHomography(path);
      EXPECT_GT(std::abs(cv::determinant(h)), 0) << path;
    }
  }
  // LoadHPatchesPairs passes over a sequence or pair without ground truth
  // (v_calder has none): the count is what catches a missing H_1_k.
  EXPECT_EQ(LoadHPatchesPairs(dir + "/imgs").size(), testing::kHPatchesPairs);
}

// VPR-Bench's ground truth of 13 datasets (vprbench_gt's 12 and corridor):
// the .npy reader against the CSV conversions.
TEST(NpyData, EveryVprBenchGroundTruthNpyEqualsItsCsv) {
  LOWVIS_DATASET_OR_SKIP(root, "vprbench_gt");
  LOWVIS_DATASET_OR_SKIP(corridor, "vprbench_corridor");
  size_t checked = 0;
  std::vector<fs::path> dirs = {corridor};
  for (const auto& e : fs::directory_iterator(root)) {
    if (e.is_directory()) dirs.push_back(e.path());
  }
  // Every dataset folder has both files: one missing fails, not passes unread.
  for (const fs::path& d : dirs) {
    const fs::path npy = d / "ground_truth_new.npy", csv = d / "ground_truth_new.csv";
    EXPECT_TRUE(fs::is_regular_file(npy)) << "missing " << npy;
    EXPECT_TRUE(fs::is_regular_file(csv)) << "missing " << csv;
    if (!fs::is_regular_file(npy) || !fs::is_regular_file(csv)) continue;
    EXPECT_EQ(ReadVprBenchGroundTruthNpy(npy.string()), ReadPlaceGroundTruthCsv(csv.string())) << d;
    ++checked;
  }
  EXPECT_EQ(checked, testing::kVprBenchGtFiles);
}

}  // namespace
}  // namespace lowvis
