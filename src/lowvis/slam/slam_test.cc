// Tests of the SLAM layer without data sets: a textured plane rendered by
// plane-induced warping (an independent renderer: cv::remap of a photograph
// along rays intersected with the plane z = 2 m) for a known camera path,
// the keyframe policy by hand, and the front end's bad-input behaviour.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "lowvis/features/test_images.h"
#include "lowvis/geometry/testing/fr1_camera.h"
#include "lowvis/slam/keyframe_policy.h"
#include "lowvis/slam/odometry.h"
#include "lowvis/slam/rgbd_frame.h"
#include "lowvis/slam/slam_system.h"

namespace lowvis::slam {
namespace {

PinholeCamera TestCamera() { return lowvis::testing::Fr1Camera(false); }

cv::Mat PlaneTexture() {
  cv::Mat tex = cv::imread("/usr/share/doc/opencv-doc/examples/data/graf1.png", cv::IMREAD_GRAYSCALE);
  if (tex.empty()) tex = lowvis::testing::RenderTexture(cv::Size(800, 640), 3);
  return tex;
}

// The plane z = 2 m of the world seen from world_from_cam: texture pixel =
// (x, y) / 2 mm + the texture centre, mirrored outside it.
RgbdFrame RenderPlane(const cv::Mat& texture,
                      const PinholeCamera& cam,
                      const Eigen::Isometry3d& world_from_cam,
                      double t) {
  cv::Mat map_x(cam.height, cam.width, CV_32F), map_y(cam.height, cam.width, CV_32F);
  cv::Mat depth(cam.height, cam.width, CV_32F);
  const Eigen::Matrix3d r = world_from_cam.linear();
  const Eigen::Vector3d o = world_from_cam.translation();
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3d ray((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0);
      const Eigen::Vector3d w = r * ray;
      const double s = (2.0 - o.z()) / w.z();
      const Eigen::Vector3d p = o + s * w;
      map_x.at<float>(y, x) = static_cast<float>(p.x() / 0.002 + texture.cols / 2.0);
      map_y.at<float>(y, x) = static_cast<float>(p.y() / 0.002 + texture.rows / 2.0);
      depth.at<float>(y, x) = static_cast<float>(s);  // ray z = 1: s is the depth
    }
  }
  RgbdFrame f;
  f.timestamp = t;
  cv::remap(texture, f.image, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  f.depth_m = depth;
  return f;
}

Eigen::Isometry3d PathPose(int i) {
  // 2 cm and 0.4 degrees of yaw per frame, a gentle arc.
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(0.02 * i, 0.005 * i, 0.0);
  p.linear() = Eigen::AngleAxisd(0.4 * i * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return p;
}

TEST(KeyframePolicy, FiveDegreesOrTenCentimetres) {
  KeyframePolicyOptions o;
  const Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
  b.translation() = Eigen::Vector3d(0.0, 0.0, 0.099);
  EXPECT_FALSE(NeedsKeyframe(a, b, o));
  b.translation() = Eigen::Vector3d(0.0, 0.06, 0.081);  // |t| = 0.1008
  EXPECT_TRUE(NeedsKeyframe(a, b, o));
  b = Eigen::Isometry3d::Identity();
  b.linear() = Eigen::AngleAxisd(4.9 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_FALSE(NeedsKeyframe(a, b, o));
  b.linear() = Eigen::AngleAxisd(5.1 * M_PI / 180, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  EXPECT_TRUE(NeedsKeyframe(a, b, o));
  // Relative to the last node, not to the origin.
  Eigen::Isometry3d c = b;
  c.translation() = Eigen::Vector3d(0.05, 0, 0);
  Eigen::Isometry3d d = c;
  d.translation() = Eigen::Vector3d(0.12, 0, 0);
  EXPECT_FALSE(NeedsKeyframe(c, d, o));
  o.min_translation_m = 0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

TEST(RgbdFrame, BackProjectsKeypointsWithDepthOnly) {
  const PinholeCamera cam = TestCamera();
  RgbdFrame f = RenderPlane(PlaneTexture(), cam, Eigen::Isometry3d::Identity(), 0);
  // Punch a hole of no depth into the left half.
  f.depth_m(cv::Rect(0, 0, cam.width / 2, cam.height)).setTo(0);
  const auto det = CreateKeypointDetector("orb-grid", 500);
  const auto ext = CreateDescriptorExtractor("orb", "orb-grid");
  const FrameFeatures ff = ExtractFrameFeatures(f, cam, *det, *ext);
  ASSERT_GT(ff.keypoints.size(), 200u);
  int with = 0;
  for (size_t i = 0; i < ff.keypoints.size(); ++i) {
    const cv::Point2f& p = ff.keypoints[i].pt;
    if (p.x < cam.width / 2.0 + 1) {
      EXPECT_FALSE(ff.HasDepth(i)) << p;
      continue;
    }
    if (!ff.HasDepth(i)) continue;
    ++with;
    // On the plane z = 2 and on the keypoint's ray.
    EXPECT_NEAR(ff.points_in_cam[i].z(), 2.0, 1e-5);
    EXPECT_NEAR(ff.points_in_cam[i].x() / 2.0 * cam.fx + cam.cx, std::round(p.x), 1.0);
  }
  EXPECT_EQ(with, ff.num_with_depth);
  EXPECT_GT(with, 100);
}

TEST(RgbdFrame, RejectsBadInput) {
  const PinholeCamera cam = TestCamera();
  const auto det = CreateKeypointDetector("orb-grid", 500);
  const auto ext = CreateDescriptorExtractor("orb", "orb-grid");
  RgbdFrame f;
  f.image = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
  f.depth_m = cv::Mat(cam.height, cam.width, CV_16UC1, cv::Scalar(0));
  EXPECT_THROW(ExtractFrameFeatures(f, cam, *det, *ext), std::invalid_argument);
  f.depth_m = cv::Mat(cam.height / 2, cam.width, CV_32FC1, cv::Scalar(1));
  EXPECT_THROW(ExtractFrameFeatures(f, cam, *det, *ext), std::invalid_argument);
  f.depth_m = cv::Mat(cam.height, cam.width, CV_32FC1, cv::Scalar(1));
  const FrameFeatures black = ExtractFrameFeatures(f, cam, *det, *ext);
  EXPECT_TRUE(black.keypoints.empty());
  EXPECT_EQ(black.descriptors.rows, 0);
}

// The front end alone on the plane: every pose within 7 mm / 0.2 deg of the truth after 12 frames (measured:
// 5 mm / 0.15 deg; a plane at 2 m is the weakest case for PnP).
TEST(Odometry, TracksATexturedPlane) {
  const PinholeCamera cam = TestCamera();
  const cv::Mat tex = PlaneTexture();
  const auto det = CreateKeypointDetector("orb-grid", 1000);
  const auto ext = CreateDescriptorExtractor("orb", "orb-grid");
  Odometry odo(OdometryOptions{}, cam, cv::NORM_HAMMING);
  for (int i = 0; i < 12; ++i) {
    const RgbdFrame f = RenderPlane(tex, cam, PathPose(i), i / 30.0);
    auto ff = std::make_shared<FrameFeatures>(ExtractFrameFeatures(f, cam, *det, *ext));
    const OdometryResult r = odo.Track(ff);
    ASSERT_TRUE(r.tracked()) << "frame " << i << ": " << r.state.reason;
    const Eigen::Isometry3d error = PathPose(i).inverse() * r.world_from_cam;
    EXPECT_LT(error.translation().norm(), 0.007) << "frame " << i;
    EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle() * 180 / M_PI, 0.2) << "frame " << i;
  }
}

TEST(Odometry, BlackFramesAreLostWithAReason) {
  const PinholeCamera cam = TestCamera();
  const auto det = CreateKeypointDetector("orb-grid", 1000);
  const auto ext = CreateDescriptorExtractor("orb", "orb-grid");
  Odometry odo(OdometryOptions{}, cam, cv::NORM_HAMMING);
  RgbdFrame black;
  black.image = cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
  black.depth_m = cv::Mat(cam.height, cam.width, CV_32FC1, cv::Scalar(0));
  auto ff = std::make_shared<FrameFeatures>(ExtractFrameFeatures(black, cam, *det, *ext));
  OdometryResult r = odo.Track(ff);
  EXPECT_FALSE(r.tracked());
  EXPECT_NE(r.state.reason.find("not initialised"), std::string::npos) << r.state.reason;
  // Start on the plane, then a black frame: lost, with the last pose kept.
  const cv::Mat tex = PlaneTexture();
  auto f0 = std::make_shared<FrameFeatures>(
      ExtractFrameFeatures(RenderPlane(tex, cam, PathPose(0), 0.0), cam, *det, *ext));
  ASSERT_TRUE(odo.Track(f0).tracked());
  ff->timestamp = 0.1;
  r = odo.Track(ff);
  EXPECT_FALSE(r.tracked());
  EXPECT_EQ(r.state.reason, "no keypoints");
  EXPECT_TRUE(r.world_from_cam.isApprox(Eigen::Isometry3d::Identity()));
}

SlamResult RunPlane(bool threaded, int frames, const std::vector<int>& black = {}) {
  const PinholeCamera cam = TestCamera();
  const cv::Mat tex = PlaneTexture();
  SlamOptions o;
  o.threaded = threaded;
  SlamSystem system(o, cam);
  for (int i = 0; i < frames; ++i) {
    RgbdFrame f = RenderPlane(tex, cam, PathPose(i), i / 30.0);
    if (std::find(black.begin(), black.end(), i) != black.end()) f.image.setTo(0);
    system.Process(f);
  }
  return system.Finish();
}

TEST(SlamSystem, PlanePathGivesNodesLinksAndPoses) {
  const SlamResult r = RunPlane(true, 30);
  ASSERT_EQ(r.trajectory.size(), 30u);
  // 0.6 m along x: a node every 0.1 m (or 5 degrees) -> 6 or 7 nodes.
  EXPECT_GE(r.summary.nodes, 6);
  EXPECT_LE(r.summary.nodes, 8);
  EXPECT_GE(r.summary.links, r.summary.nodes - 1);
  EXPECT_EQ(r.summary.dropped, 0);
  EXPECT_EQ(r.summary.tracking_losses, 0);
  for (size_t i = 0; i < r.trajectory.size(); ++i) {
    const Eigen::Isometry3d e = PathPose(static_cast<int>(i)).inverse() * r.trajectory[i].world_from_cam;
    EXPECT_LT(e.translation().norm(), 0.005) << "frame " << i;
  }
}

TEST(SlamSystem, ThreadedAndInlineRunsGiveTheSameTrajectory) {
  const SlamResult a = RunPlane(true, 20);
  const SlamResult b = RunPlane(false, 20);
  const SlamResult c = RunPlane(true, 20);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  ASSERT_EQ(a.trajectory.size(), c.trajectory.size());
  for (size_t i = 0; i < a.trajectory.size(); ++i) {
    EXPECT_TRUE(a.trajectory[i].world_from_cam.matrix() == b.trajectory[i].world_from_cam.matrix());
    EXPECT_TRUE(a.trajectory[i].world_from_cam.matrix() == c.trajectory[i].world_from_cam.matrix());
  }
}

TEST(SlamSystem, BlackFramesAreLostThenTrackingResumes) {
  const SlamResult r = RunPlane(true, 20, {8, 9, 10});
  EXPECT_EQ(r.summary.tracking_losses, 1);
  EXPECT_EQ(r.summary.lost_frames, 3);
  ASSERT_EQ(r.frames.size(), 20u);
  EXPECT_EQ(r.frames[9].state.status, TrackingStatus::kLost);
  EXPECT_EQ(r.frames[9].state.reason, "no keypoints");
  EXPECT_NE(r.frames[11].state.status, TrackingStatus::kLost);
  // Every frame has a pose; the ones after the gap are right again.
  ASSERT_EQ(r.trajectory.size(), 20u);
  for (int i : {11, 15, 19}) {
    const Eigen::Isometry3d e = PathPose(i).inverse() * r.trajectory[static_cast<size_t>(i)].world_from_cam;
    EXPECT_LT(e.translation().norm(), 0.01) << "frame " << i;
  }
}

TEST(SlamSystem, OneFrameAndNoFramesAreFine) {
  const SlamResult one = RunPlane(true, 1);
  EXPECT_EQ(one.trajectory.size(), 1u);
  EXPECT_EQ(one.summary.nodes, 1);
  EXPECT_EQ(one.summary.links, 0);
  const SlamResult none = RunPlane(true, 0);
  EXPECT_TRUE(none.trajectory.empty());
  EXPECT_EQ(none.summary.nodes, 0);
}

TEST(SlamSystem, BadOptionsAreRejected) {
  SlamOptions o;
  o.descriptor = "nope";
  EXPECT_THROW(SlamSystem(o, TestCamera()), std::invalid_argument);
  o = SlamOptions{};
  o.max_features = 0;
  EXPECT_THROW(SlamSystem(o, TestCamera()), std::invalid_argument);
  o = SlamOptions{};
  PinholeCamera bad = TestCamera();
  bad.fx = -1;
  EXPECT_THROW(SlamSystem(o, bad), std::invalid_argument);
}

}  // namespace
}  // namespace lowvis::slam
