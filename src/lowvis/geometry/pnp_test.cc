#include "lowvis/geometry/pnp.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lowvis/core/rng.h"
#include "lowvis/geometry/testing/fr1_camera.h"

namespace lowvis {
namespace {

PinholeCamera Fr1() { return lowvis::testing::Fr1Camera(); }

// A known pose, points in front of the camera, projected with distortion;
// `outliers` of them moved to random pixels.
struct Scene {
  Eigen::Isometry3d cam_from_world;
  std::vector<Eigen::Vector3d> world;
  std::vector<cv::Point2f> pixels;
};

Scene MakeScene(int n, int outliers, double noise_px, uint64_t seed) {
  Rng rng(seed);
  Scene s;
  s.cam_from_world = Eigen::Isometry3d::Identity();
  s.cam_from_world.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, -0.1).normalized()).toRotationMatrix();
  s.cam_from_world.translation() = Eigen::Vector3d(0.1, -0.05, 0.3);
  const PinholeCamera cam = Fr1();
  const Eigen::Isometry3d world_from_cam = s.cam_from_world.inverse();
  while (static_cast<int>(s.world.size()) < n) {
    const Eigen::Vector3d pc(rng.Uniform(-0.8, 0.8), rng.Uniform(-0.6, 0.6), rng.Uniform(1.0, 3.0));
    const cv::Point2d px = cam.Project(pc);
    if (px.x < 0 || px.y < 0 || px.x > 639 || px.y > 479) continue;
    s.world.push_back(world_from_cam * pc);
    s.pixels.emplace_back(static_cast<float>(px.x + rng.Normal(0, noise_px)),
                          static_cast<float>(px.y + rng.Normal(0, noise_px)));
  }
  for (int i = 0; i < outliers; ++i) {
    s.pixels[static_cast<size_t>(i)] =
        cv::Point2f(static_cast<float>(rng.Uniform(0, 639)), static_cast<float>(rng.Uniform(0, 479)));
  }
  return s;
}

TEST(EpnpRansac, RecoversAKnownPoseWithDistortionAndOutliers) {
  const Scene s = MakeScene(200, 60, 0.5, 3);
  const PnpResult r = EstimatePoseEpnpRansac(s.world, s.pixels, Fr1());
  ASSERT_TRUE(r.ok);
  const Eigen::Isometry3d e = s.cam_from_world.inverse() * r.cam_from_world;
  EXPECT_LT(e.translation().norm(), 0.005);
  EXPECT_LT(Eigen::AngleAxisd(e.linear()).angle() * 180 / M_PI, 0.1);
  // Most of the 140 true correspondences are kept, few of the 60 outliers.
  int true_kept = 0, false_kept = 0;
  for (int i : r.inliers) (i < 60 ? false_kept : true_kept)++;
  EXPECT_GE(true_kept, 135);
  EXPECT_LE(false_kept, 3);
  EXPECT_LT(r.rms_px, 1.0);
}

TEST(EpnpRansac, TooFewOrNoConsensusIsNotOk) {
  const Scene s = MakeScene(3, 0, 0, 4);
  EXPECT_FALSE(EstimatePoseEpnpRansac(s.world, s.pixels, Fr1()).ok);
  const Scene all_bad = MakeScene(40, 40, 0, 5);
  EXPECT_FALSE(EstimatePoseEpnpRansac(all_bad.world, all_bad.pixels, Fr1()).ok);
  EXPECT_FALSE(EstimatePoseEpnpRansac({}, {}, Fr1()).ok);
}

TEST(EpnpRansac, BadArgumentsThrow) {
  const Scene s = MakeScene(20, 0, 0, 6);
  std::vector<cv::Point2f> fewer(s.pixels.begin(), s.pixels.end() - 1);
  EXPECT_THROW(EstimatePoseEpnpRansac(s.world, fewer, Fr1()), std::invalid_argument);
  PnpRansacOptions o;
  o.reprojection_px = 0;
  EXPECT_THROW(EstimatePoseEpnpRansac(s.world, s.pixels, Fr1(), o), std::invalid_argument);
  o = PnpRansacOptions{};
  o.min_inliers = 3;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace lowvis
