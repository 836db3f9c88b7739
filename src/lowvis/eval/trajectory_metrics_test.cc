// ATE / RPE against analytic cases (SLAM_VPR.md §2.5) and hand-computed
// transforms; the real-data figures are in tum_data_test.cc.
#include "lowvis/eval/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "lowvis/eval/trajectory_plot.h"

namespace lowvis {
namespace {

Eigen::Isometry3d Pose(const Eigen::Vector3d& t, const Eigen::Matrix3d& r = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = r;
  p.translation() = t;
  return p;
}

Eigen::Matrix3d Rz(double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitZ()).matrix();
}

// A smooth 3-D path with rotation, `n` poses at `rate` Hz from t = 100 s.
Trajectory Wiggly(size_t n, double rate = 30) {
  Trajectory t;
  for (size_t k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) / rate;
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.6 * std::sin(s), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.3 * std::cos(0.7 * s), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.2 * s, Eigen::Vector3d::UnitY()))
                                  .matrix();
    t.push_back({100 + s, Pose({0.8 * std::cos(s), 0.5 * std::sin(1.3 * s), 0.1 * s}, r)});
  }
  return t;
}

TEST(ComputeAte, RigidTransformOfGroundTruthGivesZero) {
  const Trajectory gt = Wiggly(200);
  const Eigen::Isometry3d t_world =
      Pose({1.5, -2, 0.7}, (Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized())).matrix());
  Trajectory est = gt;
  for (StampedPose& p : est) p.world_from_cam = t_world * p.world_from_cam;
  const AteResult ate = ComputeAte(gt, est);
  ASSERT_EQ(ate.pairs, 200u);
  EXPECT_LT(ate.rmse, 1e-9);
  EXPECT_LT(ate.max, 1e-9);
  // The alignment undoes the world change.
  EXPECT_LT((ate.gt_from_est.matrix() - t_world.inverse().matrix()).norm(), 1e-9);
  const RpeResult rpe = ComputeRpe(gt, est);
  ASSERT_GT(rpe.pairs, 100u);
  EXPECT_LT(rpe.trans_max, 1e-9);
  EXPECT_LT(rpe.rot_rmse_deg, 1e-5);
}

TEST(ComputeAte, ConstantOffsetOnHalfThePosesGivesHalfTheOffset) {
  // Points on a closed 3-D curve sampled at 100 equal angles; the even-indexed
  // and odd-indexed halves have the same centroid, so the best rigid fit is the
  // translation by -c/2 (W stays symmetric positive definite: R = I) and every
  // error is |c|/2.
  Trajectory gt, est;
  const Eigen::Vector3d c(0.03, -0.04, 0.12);  // |c| = 0.13
  for (int k = 0; k < 100; ++k) {
    const double th = 2 * M_PI * k / 100;
    const Eigen::Vector3d p(2 * std::cos(th), std::sin(th), 0.5 * std::sin(3 * th));
    gt.push_back({10 + 0.05 * k, Pose(p)});
    est.push_back({10 + 0.05 * k, Pose(k % 2 == 0 ? p + c : p)});
  }
  const AteResult ate = ComputeAte(gt, est);
  ASSERT_EQ(ate.pairs, 100u);
  EXPECT_NEAR(ate.rmse, 0.065, 1e-12);
  EXPECT_NEAR(ate.mean, 0.065, 1e-12);
  EXPECT_NEAR(ate.median, 0.065, 1e-12);
  EXPECT_NEAR(ate.min, 0.065, 1e-12);
  EXPECT_NEAR(ate.max, 0.065, 1e-12);
  EXPECT_NEAR(ate.std, 0, 1e-9);
  EXPECT_LT((ate.gt_from_est.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((ate.gt_from_est.translation() + c / 2).norm(), 1e-12);
}

TEST(ComputeAte, OffsetOnTheFirstHalfOfALineGivesItsClosedForm) {
  // Collinear points along x: the fit may rotate about x only, which changes
  // nothing for an offset along x; with the first half shifted by d along x,
  // least squares moves everything by -d/2: every error is d/2.
  Trajectory gt, est;
  const double d = 0.08;
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d p(0.01 * k, 0, 0);
    gt.push_back({static_cast<double>(k), Pose(p)});
    est.push_back({static_cast<double>(k), Pose(k < 20 ? p + Eigen::Vector3d(d, 0, 0) : p)});
  }
  const AteResult ate = ComputeAte(gt, est);
  ASSERT_EQ(ate.pairs, 40u);
  EXPECT_NEAR(ate.rmse, d / 2, 1e-12);
  EXPECT_NEAR(ate.median, d / 2, 1e-12);
}

TEST(ComputeAte, PairsFollowTheAssociationWithOffset) {
  const Trajectory gt = Wiggly(100);
  Trajectory est;
  // Every third pose, 1000 s later and with 5 ms of jitter.
  for (size_t k = 0; k < gt.size(); k += 3) {
    est.push_back({gt[k].timestamp + 1000 + (k % 2 == 0 ? 0.005 : -0.005), gt[k].world_from_cam});
  }
  AteOptions o;
  EXPECT_EQ(ComputeAte(gt, est, o).pairs, 0u);
  EXPECT_TRUE(std::isnan(ComputeAte(gt, est, o).rmse));
  o.offset = -1000;
  const AteResult ate = ComputeAte(gt, est, o);
  ASSERT_EQ(ate.pairs, est.size());
  EXPECT_LT(ate.rmse, 1e-9);
  EXPECT_NEAR(ate.timestamps.front(), est.front().timestamp, 1e-9);
  EXPECT_NEAR(ate.gt_timestamps.back(), gt[99].timestamp, 1e-9);
  o.max_difference = 0.005;  // strict: |dt| = 0.005 does not pair
  EXPECT_LT(ComputeAte(gt, est, o).pairs, est.size());
}

TEST(ComputeAte, EmptyInputGivesNoPairs) {
  const AteResult a = ComputeAte({}, {});
  EXPECT_EQ(a.pairs, 0u);
  EXPECT_TRUE(std::isnan(a.rmse));
  EXPECT_TRUE(a.errors.empty());
  EXPECT_EQ(ComputeAte(Wiggly(10), {}).pairs, 0u);
  EXPECT_EQ(ComputeRpe({}, Wiggly(10)).pairs, 0u);
  EXPECT_EQ(ComputeRpe(Wiggly(10), {}).pairs, 0u);
  EXPECT_TRUE(std::isnan(ComputeRpe({}, {}).trans_rmse));
  EXPECT_EQ(ComputeRpe(Wiggly(10), Wiggly(1)).pairs, 0u);
}

TEST(ComputeRpe, OneCentimetreJumpGivesExactlyOnePerFrameError) {
  const Trajectory gt = Wiggly(60);
  Trajectory est = gt;
  const Eigen::Isometry3d jump = Pose({0.006, 0, 0.008});  // 1 cm in the world frame
  for (size_t k = 30; k < est.size(); ++k) est[k].world_from_cam = jump * est[k].world_from_cam;
  RpeOptions o;
  o.delta = 1;
  o.unit = RpeUnit::kFrames;
  const RpeResult rpe = ComputeRpe(gt, est, o);
  // Pairs (i, i + 1) for i = 0 .. N - 3: a pair whose j is the last pose is dropped.
  ASSERT_EQ(rpe.pairs, 58u);
  int big = 0;
  for (size_t k = 0; k < rpe.pairs; ++k) {
    if (rpe.trans_errors[k] > 1e-9) {
      ++big;
      EXPECT_NEAR(rpe.trans_errors[k], 0.01, 1e-12);
      EXPECT_NEAR(rpe.timestamps[k], gt[29].timestamp, 1e-12);
    }
    EXPECT_LT(rpe.rot_errors_deg[k], 1e-5);
  }
  EXPECT_EQ(big, 1);
  EXPECT_NEAR(rpe.trans_max, 0.01, 1e-12);
  EXPECT_NEAR(rpe.trans_rmse, 0.01 / std::sqrt(58.0), 1e-12);
}

TEST(ComputeRpe, UsesTheToolsInverseOfTjTimesTiOrdering) {
  // gt: I, then Rz(90°) at (1, 0, 0); estimate: I, then the translation alone.
  // With rel = inv(T_j)·T_i: E = inv(rel_est)·rel_gt = est_1·inv(gt_1)
  //   = [I | (1,0,0)]·[Rz(-90°) | (0,1,0)] = [Rz(-90°) | (1,1,0)]: √2 m, 90°.
  // The textbook inv(T_i)·T_j would give E = inv(est_1)·gt_1 = [Rz(90°) | 0]: 0 m.
  Trajectory gt = {{0.0, Pose({0, 0, 0})}, {0.1, Pose({1, 0, 0}, Rz(90))}, {0.2, Pose({2, 0, 0})}};
  Trajectory est = {{0.0, Pose({0, 0, 0})}, {0.1, Pose({1, 0, 0})}, {0.2, Pose({5, 5, 5})}};
  RpeOptions o;
  o.unit = RpeUnit::kFrames;
  const RpeResult rpe = ComputeRpe(gt, est, o);
  ASSERT_EQ(rpe.pairs, 1u);
  EXPECT_NEAR(rpe.trans_errors[0], std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(rpe.rot_errors_deg[0], 90, 1e-9);
  EXPECT_NEAR(rpe.timestamps_j[0], 0.1, 1e-12);
}

TEST(ComputeRpe, DeltaInSecondsMetresAndDegreesPicksTheRightPartner) {
  // 1 cm and 1° per frame at 10 Hz.
  Trajectory t;
  for (int k = 0; k < 50; ++k) t.push_back({0.1 * k, Pose({0.01 * k, 0, 0}, Rz(k))});
  struct Case {
    RpeUnit unit;
    double delta;
    int frames;
  };
  for (const Case& c : {Case{RpeUnit::kSeconds, 0.5, 5},
                        Case{RpeUnit::kMeters, 0.03, 3},
                        Case{RpeUnit::kDegrees, 7, 7},
                        Case{RpeUnit::kRadians, 2 * M_PI / 180, 2},
                        Case{RpeUnit::kFrames, 4, 4}}) {
    RpeOptions o;
    o.unit = c.unit;
    o.delta = c.delta;
    const RpeResult r = ComputeRpe(t, t, o);
    SCOPED_TRACE(RpeUnitName(c.unit));
    // i + frames <= 48: j = 49 (the last pose) is excluded.
    ASSERT_EQ(r.pairs, static_cast<size_t>(49 - c.frames));
    for (size_t k = 0; k < r.pairs; ++k) {
      EXPECT_NEAR(r.timestamps_j[k] - r.timestamps[k], 0.1 * c.frames, 1e-9);
      EXPECT_LT(r.trans_errors[k], 1e-12);
    }
  }
}

TEST(ComputeRpe, DropsPairsFarFromTheGroundTruth) {
  // gt at 100 Hz with a hole from 101 s to 102 s; estimate at 30 Hz.
  Trajectory gt;
  for (const StampedPose& p : Wiggly(400, 100)) {
    if (p.timestamp < 101 || p.timestamp > 102) gt.push_back(p);
  }
  const Trajectory est = Wiggly(120, 30);
  RpeOptions o;
  o.unit = RpeUnit::kFrames;
  const RpeResult r = ComputeRpe(gt, est, o);
  ASSERT_GT(r.pairs, 50u);
  EXPECT_LT(r.pairs, 117u);
  for (size_t k = 0; k < r.pairs; ++k) {
    // Within 2 x 10 ms of a gt pose: outside the hole, by more than 20 ms.
    EXPECT_FALSE(r.timestamps[k] > 101.02 && r.timestamps[k] < 101.98) << r.timestamps[k];
    EXPECT_FALSE(r.timestamps_j[k] > 101.02 && r.timestamps_j[k] < 101.98) << r.timestamps_j[k];
    EXPECT_LT(r.trans_errors[k], 0.05);
  }
}

TEST(ComputeRpe, SubsamplesToMaxPairsDeterministically) {
  const Trajectory gt = Wiggly(300);
  Trajectory est = gt;
  for (size_t k = 0; k < est.size(); ++k) {
    est[k].world_from_cam.translation() += Eigen::Vector3d(0.001 * std::sin(0.3 * k), 0, 0);
  }
  RpeOptions o;
  o.unit = RpeUnit::kFrames;
  const RpeResult all = ComputeRpe(gt, est, o);
  ASSERT_EQ(all.pairs, 298u);
  o.max_pairs = 40;
  const RpeResult a = ComputeRpe(gt, est, o);
  const RpeResult b = ComputeRpe(gt, est, o);
  o.seed = 7;
  const RpeResult c = ComputeRpe(gt, est, o);
  ASSERT_EQ(a.pairs, 40u);
  EXPECT_EQ(a.timestamps, b.timestamps);
  EXPECT_NE(a.timestamps, c.timestamps);
  EXPECT_TRUE(std::is_sorted(a.timestamps.begin(), a.timestamps.end()));
  o.max_pairs = 298;  // not more pairs than that: no subsampling
  EXPECT_EQ(ComputeRpe(gt, est, o).timestamps, all.timestamps);
}

TEST(ComputeRpe, InputOrderDoesNotMatter) {
  const Trajectory gt = Wiggly(90);
  Trajectory est = Wiggly(90);
  for (size_t k = 0; k < est.size(); ++k) est[k].world_from_cam.translation().y() += 0.002 * (k % 5);
  Trajectory reversed(est.rbegin(), est.rend());
  EXPECT_DOUBLE_EQ(ComputeRpe(gt, est).trans_rmse, ComputeRpe(gt, reversed).trans_rmse);
  EXPECT_DOUBLE_EQ(ComputeAte(gt, est).rmse, ComputeAte(gt, reversed).rmse);
}

TEST(TrajectoryMetricsOptions, ValidateRejectsBadValues) {
  AteOptions a;
  a.max_difference = -1;
  EXPECT_THROW(a.Validate(), std::invalid_argument);
  EXPECT_THROW(ComputeAte({}, {}, a), std::invalid_argument);
  RpeOptions r;
  r.delta = 0;
  EXPECT_THROW(r.Validate(), std::invalid_argument);
  r.delta = 1;
  r.offset = std::nan("");
  EXPECT_THROW(r.Validate(), std::invalid_argument);
  EXPECT_THROW(ParseRpeUnit("minutes"), std::invalid_argument);
  EXPECT_EQ(ParseRpeUnit("deg"), RpeUnit::kDegrees);
  EXPECT_EQ(ParseRpeUnit("f"), RpeUnit::kFrames);
  try {
    r.delta = -2;
    r.offset = 0;
    r.Validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("delta"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-2"), std::string::npos) << e.what();
  }
}

TEST(TrajectoryPlot, DrawsTheTopViewAndErrorsAndCopesWithNoPairs) {
  const Trajectory gt = Wiggly(120);
  Trajectory est = gt;
  for (size_t k = 0; k < est.size(); ++k) est[k].world_from_cam.translation().x() += 0.0005 * k;
  const AteResult ate = ComputeAte(gt, est);
  const RpeResult rpe = ComputeRpe(gt, est);
  const cv::Mat top = RenderTrajectoryTopView(ate, "test", 640, 480);
  ASSERT_EQ(top.type(), CV_8UC3);
  EXPECT_EQ(top.size(), cv::Size(640, 480));
  // Coloured (non-grey) pixels: the estimate and the colour bar.
  int coloured = 0;
  for (int y = 0; y < top.rows; ++y) {
    for (int x = 0; x < top.cols; ++x) {
      const cv::Vec3b c = top.at<cv::Vec3b>(y, x);
      if (std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}) > 60) ++coloured;
    }
  }
  EXPECT_GT(coloured, 1000);
  const cv::Mat errors = RenderErrorOverTime(ate, rpe, "errors");
  EXPECT_EQ(errors.size(), cv::Size(900, 500));
  EXPECT_EQ(RenderTrajectoryTopView(AteResult{}, "empty").size(), cv::Size(900, 700));
  EXPECT_FALSE(RenderErrorOverTime(AteResult{}, RpeResult{}, "empty").empty());
  EXPECT_THROW(RenderTrajectoryTopView(ate, "small", 100, 100), std::invalid_argument);
}

}  // namespace
}  // namespace lowvis
