#include "lowvis/geometry/camera.h"
#include "lowvis/geometry/testing/fr1_camera.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace lowvis {
namespace {

PinholeCamera Fr1() { return lowvis::testing::Fr1Camera(); }

TEST(PinholeCamera, ProjectWithoutDistortionIsTheHandFormula) {
  PinholeCamera c = Fr1();
  c.distortion = {};
  const cv::Point2d p = c.Project({0.3, -0.2, 1.5});
  EXPECT_NEAR(p.x, 517.306408 * 0.2 + 318.643040, 1e-9);
  EXPECT_NEAR(p.y, 516.469215 * (-0.2 / 1.5) + 255.313989, 1e-9);
  const Eigen::Vector3d back = c.BackProject(cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)), 1.5);
  EXPECT_NEAR(back.x(), 0.3, 1e-5);
  EXPECT_NEAR(back.y(), -0.2, 1e-5);
}

TEST(PinholeCamera, ProjectAgreesWithOpenCvAndBackProjectInvertsIt) {
  const PinholeCamera c = Fr1();
  const std::vector<cv::Point3d> pts = {{0.0, 0.0, 1.0}, {0.4, 0.3, 1.2}, {-0.5, 0.35, 1.4}, {0.2, -0.3, 2.5}};
  std::vector<cv::Point2d> ref;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), c.K(), c.DistortionCoeffs(), ref);
  for (size_t i = 0; i < pts.size(); ++i) {
    const cv::Point2d p = c.Project({pts[i].x, pts[i].y, pts[i].z});
    EXPECT_NEAR(p.x, ref[i].x, 1e-6);
    EXPECT_NEAR(p.y, ref[i].y, 1e-6);
    const Eigen::Vector3d back =
        c.BackProject(cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)), pts[i].z);
    EXPECT_NEAR(back.x(), pts[i].x, 2e-4) << i;
    EXPECT_NEAR(back.y(), pts[i].y, 2e-4) << i;
    EXPECT_DOUBLE_EQ(back.z(), pts[i].z);
  }
}

TEST(PinholeCamera, ValidateNamesTheField) {
  PinholeCamera c = Fr1();
  c.fx = 0;
  try {
    c.Validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("camera.fx"), std::string::npos) << e.what();
  }
  c = Fr1();
  c.distortion[2] = std::nan("");
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  c = Fr1();
  c.width = 0;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  EXPECT_NO_THROW(Fr1().Validate());
}

}  // namespace
}  // namespace lowvis
