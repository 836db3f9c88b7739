#include "lowvis/vp/vanishing_points.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "lowvis/core/rng.h"
#include "lowvis/eval/synthetic.h"
#include "lowvis/eval/vp_metrics.h"
#include "lowvis/lines/elsed.h"
#include "lowvis/vp/fsg.h"

namespace lowvis {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A Manhattan box room seen from inside with known K and R (camera frame:
// x right, y down, z forward; X_cam = R X_world).
struct Scene {
  cv::Matx33d K;
  cv::Matx33d R;
  cv::Size size{640, 480};
  Segments segments;
  std::vector<int> axis;  // world axis of each segment, -1 for clutter
};

// Liang-Barsky clip of p0-p1 to [xmin, xmax] x [ymin, ymax]; false if outside.
bool Clip(cv::Point2d* p0, cv::Point2d* p1, double xmin, double xmax, double ymin, double ymax) {
  double t0 = 0, t1 = 1;
  const double dx = p1->x - p0->x, dy = p1->y - p0->y;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {p0->x - xmin, xmax - p0->x, p0->y - ymin, ymax - p0->y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0) t0 = std::max(t0, t);
    else t1 = std::min(t1, t);
  }
  if (t0 >= t1) return false;
  const cv::Point2d a = *p0;
  *p0 = a + t0 * cv::Point2d(dx, dy);
  *p1 = a + t1 * cv::Point2d(dx, dy);
  return true;
}

Scene BoxRoom(uint64_t seed, double noise_px, int clutter, double yaw_deg, double pitch_deg,
              double roll_deg, double f = 600) {
  Scene s;
  s.K = cv::Matx33d(f, 0, 319.5, 0, f, 239.5, 0, 0, 1);
  cv::Matx33d Ry, Rx, Rz;
  cv::Rodrigues(cv::Vec3d(0, yaw_deg * kDeg, 0), Ry);
  cv::Rodrigues(cv::Vec3d(pitch_deg * kDeg, 0, 0), Rx);
  cv::Rodrigues(cv::Vec3d(0, 0, roll_deg * kDeg), Rz);
  s.R = Rz * Rx * Ry;
  Rng rng(seed);
  const double lo[3] = {-4, -1.6, -5}, hi[3] = {4, 1.4, 9};
  // Grid lines on each face: for face normal axis a at lo or hi, lines along
  // the two other axes at regular offsets.
  for (int a = 0; a < 3; ++a) {
    for (int side = 0; side < 2; ++side) {
      const double plane = side == 0 ? lo[a] : hi[a];
      for (int along = 0; along < 3; ++along) {
        if (along == a) continue;
        const int other = 3 - a - along;
        for (int k = 1; k <= 7; ++k) {
          const double off = lo[other] + (hi[other] - lo[other]) * k / 8.0;
          cv::Vec3d A, B;
          A[a] = B[a] = plane;
          A[other] = B[other] = off;
          A[along] = lo[along];
          B[along] = hi[along];
          cv::Vec3d ca = s.R * A, cb = s.R * B;
          const double zmin = 0.3;
          if (ca[2] < zmin && cb[2] < zmin) continue;
          if (ca[2] < zmin) ca = ca + (cb - ca) * ((zmin - ca[2]) / (cb[2] - ca[2]));
          if (cb[2] < zmin) cb = cb + (ca - cb) * ((zmin - cb[2]) / (ca[2] - cb[2]));
          const cv::Vec3d pa = s.K * ca, pb = s.K * cb;
          cv::Point2d p0(pa[0] / pa[2], pa[1] / pa[2]), p1(pb[0] / pb[2], pb[1] / pb[2]);
          if (!Clip(&p0, &p1, 2, s.size.width - 3, 2, s.size.height - 3)) continue;
          // Break the image line into detected-looking pieces.
          const double len = cv::norm(p1 - p0);
          double t = rng.Uniform(0, 10);
          while (t < len - 15) {
            const double piece = std::min(len - t, rng.Uniform(20, 140));
            const cv::Point2d q0 = p0 + (p1 - p0) * (t / len);
            const cv::Point2d q1 = p0 + (p1 - p0) * ((t + piece) / len);
            s.segments.push_back({static_cast<float>(q0.x + rng.Normal(0, noise_px)),
                                  static_cast<float>(q0.y + rng.Normal(0, noise_px)),
                                  static_cast<float>(q1.x + rng.Normal(0, noise_px)),
                                  static_cast<float>(q1.y + rng.Normal(0, noise_px)), 1});
            s.axis.push_back(along);
            t += piece + rng.Uniform(3, 25);
          }
        }
      }
    }
  }
  for (int i = 0; i < clutter; ++i) {
    const double x = rng.Uniform(0, s.size.width), y = rng.Uniform(0, s.size.height);
    const double ang = rng.Uniform(0, 3.14159265), l = rng.Uniform(15, 70);
    s.segments.push_back({static_cast<float>(x), static_cast<float>(y),
                          static_cast<float>(x + l * std::cos(ang)),
                          static_cast<float>(y + l * std::sin(ang)), 1});
    s.axis.push_back(-1);
  }
  return s;
}

std::vector<cv::Vec3d> TrueDirections(const Scene& s) {
  std::vector<cv::Vec3d> d;
  for (int j = 0; j < 3; ++j) d.push_back(s.R * cv::Vec3d(j == 0, j == 1, j == 2));
  return d;
}

PinholeCamera Camera(const Scene& s) { return {s.K(0, 0), s.K(1, 1), s.K(0, 2), s.K(1, 2)}; }

cv::Vec3d TrueHorizon(const Scene& s) {
  const cv::Vec3d l = s.K.inv().t() * (s.R * cv::Vec3d(0, 1, 0));
  return l / std::hypot(l[0], l[1]);
}

TEST(VpEstimator, CalibratedBoxRoomWithNoiseAndClutter) {
  const double poses[][3] = {{0, 0, 0}, {25, -8, 3}, {-38, 12, -4}, {50, 5, 2}, {10, -15, 6}};
  int p = 0;
  for (const auto& pose : poses) {
    const Scene s = BoxRoom(100 + p++, 0.5, 80, pose[0], pose[1], pose[2]);
    ASSERT_GT(s.segments.size(), 100u);
    VpEstimator est;
    VpResult r;
    est.EstimateCalibrated(s.segments, s.size, Camera(s), &r);
    ASSERT_EQ(r.status, VpStatus::kOk);
    ASSERT_EQ(r.vps.size(), 3u);
    EXPECT_TRUE(r.calibrated);
    std::vector<cv::Vec3d> dirs;
    for (const auto& vp : r.vps) dirs.push_back(vp.direction);
    // Orthonormal frame.
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(cv::norm(dirs[a]), 1.0, 1e-9);
      for (int b = a + 1; b < 3; ++b) EXPECT_NEAR(dirs[a].dot(dirs[b]), 0.0, 1e-6);
    }
    for (double e : AssignedDirectionErrorsDeg(TrueDirections(s), dirs)) {
      EXPECT_LT(e, 1.0) << "pose " << pose[0] << "," << pose[1] << "," << pose[2];
    }
    // The zenith is the world's y axis, the horizon its vanishing line.
    ASSERT_GE(r.zenith, 0);
    EXPECT_LT(UndirectedAngleDeg(dirs[r.zenith], s.R * cv::Vec3d(0, 1, 0)), 1.0);
    ASSERT_TRUE(r.has_horizon);
    EXPECT_LT(HorizonError(r.horizon, TrueHorizon(s), s.size), 0.005);
    // Labels: most Manhattan segments get the VP of their axis.
    ASSERT_EQ(r.labels.size(), s.segments.size());
    std::vector<int> axis_of_vp(3, -1);
    for (int j = 0; j < 3; ++j) {
      for (int a = 0; a < 3; ++a) {
        if (UndirectedAngleDeg(dirs[j], TrueDirections(s)[a]) < 2) axis_of_vp[j] = a;
      }
    }
    int correct = 0, manhattan = 0;
    for (size_t i = 0; i < s.segments.size(); ++i) {
      if (s.axis[i] < 0 || s.segments[i].Length() < 30) continue;
      ++manhattan;
      correct += r.labels[i] >= 0 && axis_of_vp[r.labels[i]] == s.axis[i];
    }
    EXPECT_GT(correct, 0.9 * manhattan);
  }
}

TEST(VpEstimator, UncalibratedBoxRoomFindsTwoOrMoreVpsAndTheHorizon) {
  const double poses[][3] = {{25, -8, 3}, {-38, 12, -4}, {35, 5, 2}};
  int p = 0;
  for (const auto& pose : poses) {
    const Scene s = BoxRoom(200 + p++, 0.5, 80, pose[0], pose[1], pose[2]);
    VpEstimator est;
    VpResult r;
    est.EstimateUncalibrated(s.segments, s.size, &r);
    ASSERT_EQ(r.status, VpStatus::kOk);
    EXPECT_FALSE(r.calibrated);
    ASSERT_GE(r.vps.size(), 2u);
    // Each VP is one of the true ones (directions through the true K).
    const cv::Matx33d Kinv = s.K.inv();
    for (const auto& vp : r.vps) {
      double best = 90;
      for (const cv::Vec3d& d : TrueDirections(s)) best = std::min(best, UndirectedAngleDeg(Kinv * vp.point, d));
      // No orthogonality constraint: a far VP with few lines is less precise.
      EXPECT_LT(best, 2.0) << "pose " << pose[0] << "," << pose[1] << " vp " << vp.point << " lines " << vp.lines;
      EXPECT_EQ(vp.direction, cv::Vec3d(0, 0, 0));
    }
    ASSERT_TRUE(r.has_horizon);
    EXPECT_LT(HorizonError(r.horizon, TrueHorizon(s), s.size), 0.01);
  }
}

TEST(VpEstimator, SequentialTwoLineMsacWithoutSelfCalibration) {
  const Scene s = BoxRoom(300, 0.5, 80, 30, -10, 3);
  VpOptions options;
  options.self_calibrate = false;
  VpResult r;
  VpEstimator(options).EstimateUncalibrated(s.segments, s.size, &r);
  ASSERT_EQ(r.status, VpStatus::kOk);
  ASSERT_GE(r.vps.size(), 2u);
  EXPECT_EQ(r.focal_estimate, 0.0);
  const cv::Matx33d Kinv = s.K.inv();
  for (const auto& vp : r.vps) {
    double best = 90;
    for (const cv::Vec3d& d : TrueDirections(s)) best = std::min(best, UndirectedAngleDeg(Kinv * vp.point, d));
    EXPECT_LT(best, 2.0);
  }
  ASSERT_TRUE(r.has_horizon);
  EXPECT_LT(HorizonError(r.horizon, TrueHorizon(s), s.size), 0.01);
}

TEST(VpEstimator, RenderedBoxRoomThroughElsedAndFsg) {
  const Scene s = BoxRoom(7, 0.0, 0, 30, -6, 2);
  cv::Mat image = RenderSegments(s.size, s.segments, 50, 200, 2.0);
  Rng rng(1);
  AddGaussianNoise(&image, 3.0, rng);
  auto elsed = CreateElsed();
  const Segments detected = elsed->Detect(image);
  ASSERT_GT(detected.size(), 50u);
  FsgResult grouped;
  FsgGrouper().Group(detected, s.size, &grouped);
  EXPECT_LT(grouped.size(), static_cast<int>(detected.size()));
  VpResult r;
  VpEstimator().EstimateCalibrated(grouped.lines, s.size, Camera(s), &r);
  ASSERT_EQ(r.status, VpStatus::kOk);
  std::vector<cv::Vec3d> dirs;
  for (const auto& vp : r.vps) dirs.push_back(vp.direction);
  for (double e : AssignedDirectionErrorsDeg(TrueDirections(s), dirs)) EXPECT_LT(e, 1.0);
  // FSG lines as the hypotheses, the segments scored and refined.
  Segments lines;
  for (int i = 0; i < grouped.size(); ++i) {
    if (!grouped.noise[i]) lines.push_back(grouped.lines[i]);
  }
  VpEstimator().EstimateCalibrated(detected, s.size, Camera(s), &r, &lines);
  ASSERT_EQ(r.status, VpStatus::kOk);
  ASSERT_EQ(r.labels.size(), detected.size());
  dirs.clear();
  for (const auto& vp : r.vps) dirs.push_back(vp.direction);
  for (double e : AssignedDirectionErrorsDeg(TrueDirections(s), dirs)) EXPECT_LT(e, 1.0);
  VpEstimator().EstimateUncalibrated(detected, s.size, &r, &lines);
  ASSERT_EQ(r.status, VpStatus::kOk);
  ASSERT_TRUE(r.has_horizon);
  EXPECT_LT(HorizonError(r.horizon, TrueHorizon(s), s.size), 0.01);
  EXPECT_GT(r.focal_estimate, 0.0);
}

TEST(VpEstimator, TooFewLinesGiveAStatusNotAnException) {
  VpEstimator est;
  VpResult r;
  const PinholeCamera cam{600, 600, 320, 240};
  est.EstimateCalibrated({}, cv::Size(640, 480), cam, &r);
  EXPECT_EQ(r.status, VpStatus::kTooFewLines);
  EXPECT_TRUE(r.vps.empty());
  EXPECT_FALSE(r.has_horizon);
  EXPECT_EQ(r.zenith, -1);
  const Segments two = {{0, 0, 100, 0}, {0, 10, 0, 200}, {5, 5, 6, 6}};
  est.EstimateCalibrated(two, cv::Size(640, 480), cam, &r);
  EXPECT_EQ(r.status, VpStatus::kTooFewLines);
  EXPECT_EQ(r.labels, std::vector<int>(3, -1));
  est.EstimateUncalibrated({two[0]}, cv::Size(640, 480), &r);
  EXPECT_EQ(r.status, VpStatus::kTooFewLines);
  EXPECT_EQ(ToString(r.status), "too_few_lines");
  // Three identical lines: every sample is degenerate.
  const Segments same(5, Segment{10, 10, 300, 200, 1});
  est.EstimateCalibrated(same, cv::Size(640, 480), cam, &r);
  EXPECT_EQ(r.status, VpStatus::kNoConsensus);
  EXPECT_THROW(est.EstimateCalibrated(two, cv::Size(640, 480), PinholeCamera{0, 600, 320, 240}, &r),
               std::invalid_argument);
  EXPECT_THROW(est.EstimateCalibrated(two, cv::Size(640, 480), cam, nullptr), std::invalid_argument);
  VpOptions bad;
  bad.inlier_threshold_deg = 0;
  EXPECT_THROW(VpEstimator{bad}, std::invalid_argument);
}

TEST(VpEstimator, DeterministicForASeed) {
  const Scene s = BoxRoom(9, 0.8, 150, 20, -10, 4);
  VpEstimator a, b;
  VpResult ra, rb, rc;
  a.EstimateCalibrated(s.segments, s.size, Camera(s), &ra);
  a.EstimateUncalibrated(s.segments, s.size, &rc);
  a.EstimateCalibrated(s.segments, s.size, Camera(s), &rc);
  b.EstimateCalibrated(s.segments, s.size, Camera(s), &rb);
  ASSERT_EQ(ra.vps.size(), 3u);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(ra.vps[j].direction, rb.vps[j].direction);
    EXPECT_EQ(ra.vps[j].direction, rc.vps[j].direction);
  }
  EXPECT_EQ(ra.labels, rb.labels);
  EXPECT_EQ(ra.horizon, rb.horizon);
  VpResult ua, ub;
  a.EstimateUncalibrated(s.segments, s.size, &ua);
  b.EstimateUncalibrated(s.segments, s.size, &ub);
  ASSERT_EQ(ua.vps.size(), ub.vps.size());
  for (size_t j = 0; j < ua.vps.size(); ++j) EXPECT_EQ(ua.vps[j].point, ub.vps[j].point);
  // Another seed finds the same frame within the tolerance.
  VpOptions other;
  other.seed = 12345;
  VpResult ro;
  VpEstimator(other).EstimateCalibrated(s.segments, s.size, Camera(s), &ro);
  std::vector<cv::Vec3d> da, dothers;
  for (int j = 0; j < 3; ++j) {
    da.push_back(ra.vps[j].direction);
    dothers.push_back(ro.vps[j].direction);
  }
  for (double e : AssignedDirectionErrorsDeg(da, dothers)) EXPECT_LT(e, 0.5);
}

TEST(LabelSegments, PicksTheNearestVpWithinTheThreshold) {
  const std::vector<VanishingPoint> vps = {{cv::Vec3d(1000, 240, 1), {}, 0, 0},
                                           {cv::Vec3d(0, 1, 0), {}, 0, 0}};  // vertical at infinity
  const Segments segs = {{100, 240, 200, 240}, {50, 10, 50, 100}, {0, 0, 100, 100}, {3, 3, 3, 3}};
  std::vector<int> labels;
  LabelSegments(segs, vps, 2.0, &labels);
  EXPECT_EQ(labels, (std::vector<int>{0, 1, -1, -1}));
}

}  // namespace
}  // namespace lowvis
