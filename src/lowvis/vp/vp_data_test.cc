// YorkUrban accuracy of the full pipeline (ELSED -> FSG -> VP) on all 51
// images. Skipped when the dataset is absent (failed with
// LOWVIS_REQUIRE_DATA=1). The bounds sit a little below the measured values
// (docs: `lowvis eval vp`) so that a regression fails, not a re-seed.
#include <algorithm>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "lowvis/core/image.h"
#include "lowvis/eval/data_testing.h"
#include "lowvis/eval/vp_metrics.h"
#include "lowvis/eval/yorkurban.h"
#include "lowvis/lines/elsed.h"
#include "lowvis/vp/fsg.h"
#include "lowvis/vp/vanishing_points.h"

namespace lowvis {
namespace {

TEST(VpYorkUrban, HorizonAucAndVpErrorOfElsedFsg) {
  LOWVIS_DATASET_OR_SKIP(dir, "yorkurban");
  const YorkUrbanDataset ds = LoadYorkUrban(dir);
  ASSERT_EQ(ds.images.size(), testing::kYorkUrbanImages) << dir;
  const PinholeCamera cam{ds.camera.fx, ds.camera.fy, ds.camera.cx, ds.camera.cy};
  auto elsed = CreateElsed();
  FsgGrouper grouper;
  VpEstimator estimator;
  std::vector<double> cal_horizon, uncal_horizon, vp_errors;
  FsgResult grouped;
  VpResult r;
  for (const YorkUrbanImage& im : ds.images) {
    const cv::Mat gray = ReadImage(im.image_path, cv::IMREAD_GRAYSCALE);
    const Segments segments = elsed->Detect(gray);
    grouper.Group(segments, gray.size(), &grouped);
    Segments lines;
    for (int i = 0; i < grouped.size(); ++i) {
      if (!grouped.noise[i]) lines.push_back(grouped.lines[i]);
    }
    const cv::Vec3d truth = GroundTruthHorizon(im, ds.camera);
    estimator.EstimateCalibrated(segments, gray.size(), cam, &r, &lines);
    ASSERT_EQ(r.status, VpStatus::kOk) << im.name;
    cal_horizon.push_back(r.has_horizon ? HorizonError(r.horizon, truth, gray.size()) : 1e9);
    std::vector<cv::Vec3d> est;
    for (const VanishingPoint& vp : r.vps) est.emplace_back(vp.direction[0], -vp.direction[1], vp.direction[2]);
    const std::vector<double> e = AssignedDirectionErrorsDeg(
        std::vector<cv::Vec3d>(im.vp_directions.begin(), im.vp_directions.end()), est);
    vp_errors.insert(vp_errors.end(), e.begin(), e.end());
    estimator.EstimateUncalibrated(segments, gray.size(), &r, &lines);
    ASSERT_EQ(r.status, VpStatus::kOk) << im.name;
    ASSERT_GE(r.vps.size(), 2u) << im.name;
    uncal_horizon.push_back(r.has_horizon ? HorizonError(r.horizon, truth, gray.size()) : 1e9);
  }
  std::sort(vp_errors.begin(), vp_errors.end());
  const double median = vp_errors[vp_errors.size() / 2];
  EXPECT_LE(median, 1.5);
  EXPECT_GE(ErrorAucPercent(cal_horizon), 92.0);
  EXPECT_GE(ErrorAucPercent(uncal_horizon), 90.0);
  RecordProperty("calibrated_auc", std::to_string(ErrorAucPercent(cal_horizon)));
  RecordProperty("uncalibrated_auc", std::to_string(ErrorAucPercent(uncal_horizon)));
  RecordProperty("vp_median_deg", std::to_string(median));
}

}  // namespace
}  // namespace lowvis
