// The TUM reader and ATE/RPE on real data under LOWVIS_DATA (label "data").
// Each test skips with the missing path when its dataset is absent, and fails
// instead when LOWVIS_REQUIRE_DATA=1.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "lowvis/eval/data.h"
#include "lowvis/eval/trajectory_metrics.h"
#include "lowvis/eval/tum.h"

namespace lowvis {
namespace {

namespace fs = std::filesystem;

bool DataRequired() {
  const char* v = std::getenv("LOWVIS_REQUIRE_DATA");
  return v != nullptr && std::string(v) == "1";
}

// The dataset folder, or "" after GTEST_SKIP (absent, LOWVIS_REQUIRE_DATA
// unset); with LOWVIS_REQUIRE_DATA=1 RequireDataset throws and the test fails.
#define LOWVIS_DATASET_OR_SKIP(var, name)                                                           \
  std::string var;                                                                                  \
  do {                                                                                              \
    const std::optional<std::string> found = FindDataset(name);                                     \
    if (!found) {                                                                                   \
      if (DataRequired()) {                                                                         \
        ASSERT_NO_THROW(RequireDataset(name)) << "LOWVIS_REQUIRE_DATA=1 and the dataset is absent"; \
      }                                                                                             \
      GTEST_SKIP() << "dataset not found at " << DataRoot() << "/" << name                          \
                   << " (set LOWVIS_DATA to the datasets folder)";                                  \
    }                                                                                               \
    var = *found;                                                                                   \
  } while (false)

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Figures of scripts/tum_reference.py (an independent numpy implementation of
// associate.py / evaluate_ate.py / evaluate_rpe.py --fixed_delta written from
// SLAM_VPR.md §2), printed by
//   /usr/bin/python3 scripts/tum_reference.py ../shared/data/tum_trajectories/GT
//   ../shared/data/tum_trajectories/EST
// (defaults: offset 0, max_difference 0.02, RPE --delta 1 --delta_unit s and
// --delta 1 --delta_unit f), numpy 1.24.2 on Debian 12.
struct Reference {
  const char* groundtruth;
  const char* estimate;
  size_t ate_pairs;
  double ate_rmse, ate_mean, ate_median, ate_std, ate_min, ate_max;
  size_t rpe_s_pairs;
  double rpe_s_trans_rmse, rpe_s_trans_mean, rpe_s_trans_median, rpe_s_trans_max;
  double rpe_s_rot_rmse, rpe_s_rot_mean, rpe_s_rot_median;
  size_t rpe_f_pairs;
  double rpe_f_trans_rmse, rpe_f_trans_mean, rpe_f_trans_median, rpe_f_trans_max;
  double rpe_f_rot_rmse, rpe_f_rot_mean, rpe_f_rot_median;
};

const Reference kReferences[] = {
    // RGBDSLAM on fr1/xyz, every frame.
    {"freiburg1_xyz-groundtruth.txt",
     "freiburg1_xyz-rgbdslam.txt",
     786,
     0.0134734678,
     0.0120294764,
     0.0111757511,
     0.0060684456,
     0.0009387027,
     0.0347272017,
     753,
     0.0212174441,
     0.0195236640,
     0.0193085926,
     0.0481520044,
     0.9344804594,
     0.8414723284,
     0.8010853221,
     783,
     0.0057634463,
     0.0048164615,
     0.0041232830,
     0.0212122945,
     0.3529689610,
     0.3000802910,
     0.2629549724},
    // The same estimate in another world frame (evo's "drift" test file).
    {"freiburg1_xyz-groundtruth.txt",
     "freiburg1_xyz-rgbdslam_drift.txt",
     786,
     0.0134734984,
     0.0120294943,
     0.0111756824,
     0.0060684780,
     0.0009391776,
     0.0347275513,
     753,
     0.0212174866,
     0.0195237037,
     0.0193081497,
     0.0481513067,
     0.9344840015,
     0.8414757539,
     0.8010790401,
     783,
     0.0057634556,
     0.0048164659,
     0.0041230398,
     0.0212116445,
     0.3529694048,
     0.3000821235,
     0.2629055817},
    // ORB-SLAM2 RGB-D on fr2/desk, every frame (the GT has gaps).
    {"fr2_desk_groundtruth.txt",
     "fr2_desk_ORB.txt",
     2223,
     0.0081439672,
     0.0075144592,
     0.0074315651,
     0.0031396025,
     0.0003321839,
     0.0243289894,
     1998,
     0.0071611117,
     0.0065018521,
     0.0062178657,
     0.0212239186,
     0.4550054230,
     0.4016382789,
     0.3658462290,
     2060,
     0.0033809828,
     0.0029716129,
     0.0026999261,
     0.0123367475,
     0.2663783714,
     0.2198594874,
     0.1808464839},
    // ORB-SLAM mono keyframes on fr1/xyz: 32 sparse poses, aligned without
    // scale exactly as evaluate_ate.py does (its scale happens to be close to 1).
    {"freiburg1_xyz-groundtruth.txt",
     "freiburg1_xyz-ORB_kf_mono.txt",
     32,
     0.0243016323,
     0.0225982930,
     0.0210907782,
     0.0089379240,
     0.0056404177,
     0.0427347977,
     30,
     0.0314231326,
     0.0261233446,
     0.0238480768,
     0.0675818162,
     1.0733038416,
     0.9831625833,
     1.0448872188,
     30,
     0.0261133913,
     0.0196590586,
     0.0135136479,
     0.0675818162,
     0.8988390105,
     0.8078054397,
     0.7081561964},
};

TEST(TumTrajectoriesData, AteAndRpeReproduceTheReferenceFigures) {
  LOWVIS_DATASET_OR_SKIP(dir, "tum_trajectories");
  constexpr double kTol = 1e-4;
  for (const Reference& ref : kReferences) {
    SCOPED_TRACE(ref.estimate);
    const Trajectory gt = ReadTumTrajectory((fs::path(dir) / ref.groundtruth).string());
    const Trajectory est = ReadTumTrajectory((fs::path(dir) / ref.estimate).string());
    const AteResult ate = ComputeAte(gt, est);
    EXPECT_EQ(ate.pairs, ref.ate_pairs);
    EXPECT_NEAR(ate.rmse, ref.ate_rmse, kTol);
    EXPECT_NEAR(ate.mean, ref.ate_mean, kTol);
    EXPECT_NEAR(ate.median, ref.ate_median, kTol);
    EXPECT_NEAR(ate.std, ref.ate_std, kTol);
    EXPECT_NEAR(ate.min, ref.ate_min, kTol);
    EXPECT_NEAR(ate.max, ref.ate_max, kTol);

    const RpeResult s = ComputeRpe(gt, est);  // --fixed_delta --delta 1 --delta_unit s
    EXPECT_EQ(s.pairs, ref.rpe_s_pairs);
    EXPECT_NEAR(s.trans_rmse, ref.rpe_s_trans_rmse, kTol);
    EXPECT_NEAR(s.trans_mean, ref.rpe_s_trans_mean, kTol);
    EXPECT_NEAR(s.trans_median, ref.rpe_s_trans_median, kTol);
    EXPECT_NEAR(s.trans_max, ref.rpe_s_trans_max, kTol);
    EXPECT_NEAR(s.rot_rmse_deg, ref.rpe_s_rot_rmse, kTol);
    EXPECT_NEAR(s.rot_mean_deg, ref.rpe_s_rot_mean, kTol);
    EXPECT_NEAR(s.rot_median_deg, ref.rpe_s_rot_median, kTol);

    RpeOptions per_frame;
    per_frame.unit = RpeUnit::kFrames;
    const RpeResult f = ComputeRpe(gt, est, per_frame);
    EXPECT_EQ(f.pairs, ref.rpe_f_pairs);
    EXPECT_NEAR(f.trans_rmse, ref.rpe_f_trans_rmse, kTol);
    EXPECT_NEAR(f.trans_mean, ref.rpe_f_trans_mean, kTol);
    EXPECT_NEAR(f.trans_median, ref.rpe_f_trans_median, kTol);
    EXPECT_NEAR(f.trans_max, ref.rpe_f_trans_max, kTol);
    EXPECT_NEAR(f.rot_rmse_deg, ref.rpe_f_rot_rmse, kTol);
    EXPECT_NEAR(f.rot_mean_deg, ref.rpe_f_rot_mean, kTol);
    EXPECT_NEAR(f.rot_median_deg, ref.rpe_f_rot_median, kTol);
    std::printf("%s: ATE %zu pairs rmse %.6f m; RPE 1 s rmse %.6f m %.4f deg; 1 f rmse %.6f m %.4f deg\n",
                ref.estimate,
                ate.pairs,
                ate.rmse,
                s.trans_rmse,
                s.rot_rmse_deg,
                f.trans_rmse,
                f.rot_rmse_deg);
  }
}

TEST(TumTrajectoriesData, OfficialGroundTruthFilesLoad) {
  LOWVIS_DATASET_OR_SKIP(dir, "tum_trajectories");
  EXPECT_EQ(ReadTumTrajectory((fs::path(dir) / "freiburg1_xyz-groundtruth.txt").string()).size(), 3000u);
  // 20957 lines, but 1311868229.5760 appears twice: the later line counts, as
  // in the tools' dict.
  const Trajectory fr2 = ReadTumTrajectory((fs::path(dir) / "fr2_desk_groundtruth.txt").string());
  EXPECT_EQ(fr2.size(), 20956u);
  const auto dup = std::find_if(
      fr2.begin(), fr2.end(), [](const StampedPose& p) { return p.timestamp == 1311868229.5760; });
  ASSERT_NE(dup, fr2.end());
  EXPECT_NEAR(dup->world_from_cam.translation().x(), 1.4044, 1e-12);
  EXPECT_EQ(ReadTumTrajectory((fs::path(dir) / "freiburg1_xyz-rgbdslam.txt").string()).size(), 788u);
}

// Ground truth at time t: linear in position, slerp in rotation.
Eigen::Isometry3d PoseAt(const Trajectory& gt, double t) {
  auto it = std::lower_bound(
      gt.begin(), gt.end(), t, [](const StampedPose& p, double v) { return p.timestamp < v; });
  if (it == gt.begin()) return gt.front().world_from_cam;
  if (it == gt.end()) return gt.back().world_from_cam;
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  const double f = (t - a.timestamp) / (b.timestamp - a.timestamp);
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::Quaterniond(a.world_from_cam.rotation())
                   .slerp(f, Eigen::Quaterniond(b.world_from_cam.rotation()))
                   .toRotationMatrix();
  p.translation() = (1 - f) * a.world_from_cam.translation() + f * b.world_from_cam.translation();
  return p;
}

struct Consistency {
  double depth_residual_m;    // median |depth_k(projection) - z_k|
  double intensity_residual;  // median |gray_k(projection) - gray_0(pixel)|
  size_t points;
};

// Frame-0 pixels on a grid, back-projected with depth, moved by cam_k_from_cam_0
// and projected into frame k.
Consistency Check(const PinholeCamera& camera,
                  const RgbdImages& f0,
                  const RgbdImages& fk,
                  const Eigen::Isometry3d& k_from_0) {
  cv::Mat g0, gk;
  cv::cvtColor(f0.bgr, g0, cv::COLOR_BGR2GRAY);
  cv::cvtColor(fk.bgr, gk, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> pixels;
  for (int y = 4; y < f0.depth_m.rows; y += 8) {
    for (int x = 4; x < f0.depth_m.cols; x += 8) {
      if (f0.depth_m.at<float>(y, x) > 0) pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
    }
  }
  const std::vector<cv::Point2d> rays = camera.Normalize(pixels);
  std::vector<double> dz, di;
  for (size_t n = 0; n < pixels.size(); ++n) {
    const double z = f0.depth_m.at<float>(cvRound(pixels[n].y), cvRound(pixels[n].x));
    const Eigen::Vector3d p0(rays[n].x * z, rays[n].y * z, z);
    const Eigen::Vector3d pk = k_from_0 * p0;
    if (pk.z() <= 0.1) continue;
    const cv::Point2d uv = camera.Project(pk);
    const int u = cvRound(uv.x), v = cvRound(uv.y);
    if (u < 0 || v < 0 || u >= fk.depth_m.cols || v >= fk.depth_m.rows) continue;
    const float zk = fk.depth_m.at<float>(v, u);
    if (zk <= 0) continue;
    dz.push_back(std::abs(zk - pk.z()));
    di.push_back(std::abs(gk.at<uint8_t>(v, u) - g0.at<uint8_t>(cvRound(pixels[n].y), cvRound(pixels[n].x))));
  }
  return {Median(dz), Median(di), dz.size()};
}

TEST(TumFr1Desk9Frames, DepthScaleIntrinsicsAndGroundTruthAgree) {
  LOWVIS_DATASET_OR_SKIP(dir, "tum_fr1_desk_9frames");
  const RgbdSequence seq = OpenTumSequence(dir);  // fr1 from the folder name
  EXPECT_DOUBLE_EQ(seq.camera.fx, 517.306408);
  ASSERT_FALSE(seq.groundtruth.empty());
  // The lists are the full sequence's; only 9 frames' files are present.
  std::vector<RgbdFrameFiles> frames;
  for (const RgbdFrameFiles& f : seq.frames) {
    if (fs::exists(f.rgb_path) && fs::exists(f.depth_path)) frames.push_back(f);
  }
  ASSERT_EQ(frames.size(), 9u);
  const RgbdImages f0 = LoadTumFrame(frames[0]);
  const RgbdImages f0_mm = LoadTumFrame(frames[0], 1000);  // the wrong scale
  const Eigen::Isometry3d w_from_0 = PoseAt(seq.groundtruth, frames[0].rgb_timestamp);
  for (size_t k = 1; k < frames.size(); ++k) {
    SCOPED_TRACE(frames[k].rgb_path);
    const RgbdImages fk = LoadTumFrame(frames[k]);
    ASSERT_EQ(fk.depth_m.size(), fk.bgr.size());
    const Eigen::Isometry3d k_from_0 = PoseAt(seq.groundtruth, frames[k].rgb_timestamp).inverse() * w_from_0;
    const Consistency gt = Check(seq.camera, f0, fk, k_from_0);
    const Consistency inverted = Check(seq.camera, f0, fk, k_from_0.inverse());
    const Consistency scale = Check(seq.camera, f0_mm, fk, k_from_0);
    std::printf(
        "frame %zu: %zu points, median |dz| %.4f m, |dI| %.1f (inverted motion %.4f m, %.1f; "
        "depth/1000 %.4f m)\n",
        k,
        gt.points,
        gt.depth_residual_m,
        gt.intensity_residual,
        inverted.depth_residual_m,
        inverted.intensity_residual,
        scale.depth_residual_m);
    EXPECT_GT(gt.points, 2000u);
    EXPECT_LT(gt.depth_residual_m, 0.02);
    EXPECT_LT(gt.intensity_residual, 8);
    if (k >= 4) {  // enough motion (>= 4 cm) to tell the wrong conventions apart
      EXPECT_GT(inverted.intensity_residual, gt.intensity_residual);
    }
    EXPECT_GT(scale.depth_residual_m, 0.5);
  }
}

TEST(TumFr1RpyPart1, OpensEveryFrameWithGroundTruth) {
  LOWVIS_DATASET_OR_SKIP(dir, "tum_fr1_rpy_part1");
  const RgbdSequence seq = OpenTumSequence(dir);
  EXPECT_DOUBLE_EQ(seq.camera.fx, 517.306408);
  EXPECT_EQ(seq.frames.size(), 200u);
  ASSERT_FALSE(seq.groundtruth.empty());
  for (const RgbdFrameFiles& f : seq.frames) {
    EXPECT_LT(std::abs(f.depth_timestamp - f.rgb_timestamp), 0.02);
    EXPECT_GE(f.rgb_timestamp, seq.groundtruth.front().timestamp);
    EXPECT_LE(f.rgb_timestamp, seq.groundtruth.back().timestamp);
  }
  const RgbdImages last = LoadTumFrame(seq.frames.back());
  EXPECT_EQ(last.bgr.cols, 640);
  EXPECT_EQ(last.depth_m.rows, 480);
}

}  // namespace
}  // namespace lowvis
