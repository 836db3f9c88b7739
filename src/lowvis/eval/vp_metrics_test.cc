#include "lowvis/eval/vp_metrics.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace lowvis {
namespace {

const double kInf = std::numeric_limits<double>::infinity();

// The line through two points.
cv::Vec3d Through(double x0, double y0, double x1, double y1) {
  return cv::Vec3d(x0, y0, 1).cross(cv::Vec3d(x1, y1, 1));
}

TEST(HorizonError, HandComputedCases) {
  const cv::Size size(640, 480);
  const cv::Vec3d truth(0, 1, -240);  // y = 240
  EXPECT_DOUBLE_EQ(HorizonError(truth, truth, size), 0.0);
  // Shifted by 12 px: 12 / 480.
  EXPECT_NEAR(HorizonError(cv::Vec3d(0, 1, -252), truth, size), 0.025, 1e-12);
  // Any scale and sign of the coefficients.
  EXPECT_NEAR(HorizonError(cv::Vec3d(0, -3, 3 * 252), truth, size), 0.025, 1e-12);
  // Tilted: y = 240 at the left border (x = -0.5), y = 250 at the right one
  // (x = 639.5): max(0, 10) / 480.
  EXPECT_NEAR(HorizonError(Through(-0.5, 240, 639.5, 250), truth, size), 10.0 / 480, 1e-9);
  // Crossing lines: -6 px at the left, +18 px at the right: 18 / 480.
  EXPECT_NEAR(HorizonError(Through(-0.5, 234, 639.5, 258), truth, size), 18.0 / 480, 1e-9);
  // Both lines tilted the same way: the error is the vertical offset.
  EXPECT_NEAR(HorizonError(Through(-0.5, 100, 639.5, 200), Through(-0.5, 148, 639.5, 248), size),
              0.1, 1e-9);
  // A vertical line has no y at the borders.
  EXPECT_EQ(HorizonError(cv::Vec3d(1, 0, -5), truth, size), kInf);
  EXPECT_EQ(HorizonError(cv::Vec3d(0, 0, 0), truth, size), kInf);
  EXPECT_THROW(HorizonError(truth, truth, cv::Size(0, 10)), std::invalid_argument);
}

TEST(ErrorAucPercent, HandComputedCases) {
  EXPECT_DOUBLE_EQ(ErrorAucPercent({0, 0, 0}), 100.0);
  EXPECT_DOUBLE_EQ(ErrorAucPercent({}), 0.0);
  // Contributions 0.25, 0.125, 0, 0 (the failure counts) -> 0.375 / (4 * 0.25).
  EXPECT_DOUBLE_EQ(ErrorAucPercent({0, 0.125, 0.25, kInf}), 37.5);
  EXPECT_DOUBLE_EQ(ErrorAucPercent({0.5, 1.0}), 0.0);
  EXPECT_NEAR(ErrorAucPercent({0.05}, 0.1), 50.0, 1e-12);
  EXPECT_THROW(ErrorAucPercent({0.1}, 0.0), std::invalid_argument);
}

TEST(ErrorCdf, StepCurve) {
  std::vector<double> x, y;
  ErrorCdf({0.1, 0.05, 0.3, kInf}, 0.25, &x, &y);
  const std::vector<double> ex = {0, 0.05, 0.05, 0.1, 0.1, 0.25};
  const std::vector<double> ey = {0, 0, 0.25, 0.25, 0.5, 0.5};
  EXPECT_EQ(x, ex);
  EXPECT_EQ(y, ey);
  ErrorCdf({}, 0.25, &x, &y);
  EXPECT_EQ(x, (std::vector<double>{0, 0.25}));
  EXPECT_EQ(y, (std::vector<double>{0, 0}));
  ErrorCdf({0, 0}, 0.25, &x, &y);
  EXPECT_EQ(y.front(), 1.0);
}

TEST(AssignedDirectionErrorsDeg, OptimalAssignment) {
  const std::vector<cv::Vec3d> truth = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const double t = std::tan(1.0 * CV_PI / 180);
  // Permuted, sign-flipped, each off by 1 degree.
  const std::vector<cv::Vec3d> est = {{0, -1, t}, {t, 0, 1}, {1, t, 0}};
  for (double e : AssignedDirectionErrorsDeg(truth, est)) EXPECT_NEAR(e, 1.0, 1e-9);
  // A missing estimate costs 90 degrees for the direction left over.
  const std::vector<double> two = AssignedDirectionErrorsDeg(truth, {{0, 0, 1}, {1, 0, 0}});
  EXPECT_NEAR(two[0], 0, 1e-9);
  EXPECT_NEAR(two[1], 90, 1e-9);
  EXPECT_NEAR(two[2], 0, 1e-9);
  // Truth at 0 and 20 degrees, estimates at 9 and -20 degrees: greedy pairs
  // (0, 9) first and is left with (20, -20) = 49 degrees in all; the optimum
  // is (0, -20) + (20, 9) = 31 degrees.
  auto at = [](double deg) { return cv::Vec3d(std::cos(deg * CV_PI / 180), std::sin(deg * CV_PI / 180), 0); };
  const std::vector<double> opt = AssignedDirectionErrorsDeg({at(0), at(20)}, {at(9), at(-20)});
  EXPECT_NEAR(opt[0], 20, 1e-9);
  EXPECT_NEAR(opt[1], 11, 1e-9);
  EXPECT_NEAR(UndirectedAngleDeg({1, 0, 0}, {-1, 0, 0}), 0, 1e-12);
  EXPECT_NEAR(UndirectedAngleDeg({1, 0, 0}, {0, 0, 0}), 90, 1e-12);
}

}  // namespace
}  // namespace lowvis
