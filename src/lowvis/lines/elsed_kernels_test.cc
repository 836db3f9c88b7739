// ELSED's fused image kernels against OpenCV and the unfused path.
#include "lowvis/lines/internal/elsed_kernels.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/lines/elsed.h"

namespace lowvis {
namespace {

// Index of the first pixel where two planes differ, or -1.
template <typename T>
long FirstDifference(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) return static_cast<long>(i);
  }
  return -1;
}

void ExpectFusedEqualsOpenCvBlurThenGradients(const cv::Mat& gray, const std::string& what) {
  cv::Mat blurred;
  cv::GaussianBlur(gray, blurred, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
  internal::GradientPlanes reference, fused;
  internal::ComputeGradients(blurred, 30, &reference);
  internal::BlurRows scratch;
  internal::ComputeBlurredGradients(gray, 30, &scratch, &fused);
  ASSERT_EQ(fused.width, gray.cols) << what;
  ASSERT_EQ(fused.height, gray.rows) << what;
  EXPECT_EQ(FirstDifference(reference.dx, fused.dx), -1) << what << ": dx";
  EXPECT_EQ(FirstDifference(reference.dy, fused.dy), -1) << what << ": dy";
  EXPECT_EQ(FirstDifference(reference.g, fused.g), -1) << what << ": g";
  EXPECT_EQ(FirstDifference(reference.vertical, fused.vertical), -1) << what << ": vertical";
}

TEST(ElsedKernels, FusedBlurAndGradientsEqualOpenCvGaussianBlurBitForBit) {
  cv::RNG rng(7);
  // Random images hit every rounding case of the 16-bit fixed-point sums
  // (ties included); tiny ones every border case of the 5-tap kernel.
  for (const cv::Size size : {cv::Size(1, 1),
                              cv::Size(2, 3),
                              cv::Size(3, 3),
                              cv::Size(4, 7),
                              cv::Size(5, 5),
                              cv::Size(9, 2),
                              cv::Size(17, 9),
                              cv::Size(640, 480)}) {
    cv::Mat noise(size, CV_8U);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    ExpectFusedEqualsOpenCvBlurThenGradients(
        noise, "noise " + std::to_string(size.width) + "x" + std::to_string(size.height));
  }
  // The extremes: the largest sums (all 255) and the steepest steps.
  cv::Mat board(64, 48, CV_8U);
  for (int y = 0; y < board.rows; ++y) {
    for (int x = 0; x < board.cols; ++x) board.at<uint8_t>(y, x) = ((x / 3 + y / 2) % 2) ? 255 : 0;
  }
  ExpectFusedEqualsOpenCvBlurThenGradients(board, "checkerboard");
  ExpectFusedEqualsOpenCvBlurThenGradients(cv::Mat(31, 33, CV_8U, cv::Scalar(255)), "constant 255");
  // A view with a row stride larger than its width.
  cv::Mat big(120, 160, CV_8U);
  rng.fill(big, cv::RNG::UNIFORM, 0, 256);
  ExpectFusedEqualsOpenCvBlurThenGradients(big(cv::Rect(13, 7, 101, 77)), "ROI");
}

TEST(ElsedKernels, EmptyImagesGiveEmptyPlanes) {
  internal::GradientPlanes planes;
  internal::BlurRows scratch;
  for (const cv::Mat& empty : {cv::Mat(), cv::Mat(5, 0, CV_8U), cv::Mat(0, 7, CV_8U)}) {
    internal::ComputeGradients(cv::Mat(9, 9, CV_8U, cv::Scalar(3)), 30, &planes);  // non-empty before
    internal::ComputeBlurredGradients(empty, 30, &scratch, &planes);
    EXPECT_EQ(planes.width * planes.height, 0);
    EXPECT_TRUE(planes.dx.empty() && planes.dy.empty() && planes.g.empty() && planes.vertical.empty());
    internal::ComputeGradients(cv::Mat(9, 9, CV_8U, cv::Scalar(3)), 30, &planes);
    internal::ComputeGradients(empty, 30, &planes);
    EXPECT_EQ(planes.width * planes.height, 0);
    EXPECT_TRUE(planes.dx.empty() && planes.g.empty() && planes.vertical.empty());
  }
}

TEST(ElsedKernels, VerticalPlaneIsTheEdgeAxisOfEveryPixel) {
  cv::Mat img(50, 70, CV_8U);
  cv::RNG(3).fill(img, cv::RNG::UNIFORM, 0, 256);
  internal::GradientPlanes planes;
  internal::ComputeGradients(img, 1, &planes);
  int vertical = 0;
  for (size_t i = 0; i < planes.dx.size(); ++i) {
    ASSERT_EQ(planes.vertical[i], internal::IsVerticalEdge(planes.dx[i], planes.dy[i]) ? 1 : 0)
        << "pixel " << i;
    vertical += planes.vertical[i];
  }
  // Both axes occur in noise.
  EXPECT_GT(vertical, 500);
  EXPECT_LT(vertical, static_cast<int>(planes.dx.size()) - 500);
}

TEST(ElsedKernels, DefaultBlurGivesTheSegmentsOfAnOpenCvBlurredImageWithoutBlur) {
  // End to end: the fused path of the default options against ELSED without
  // its own blur on the image cv::GaussianBlur made.
  cv::Mat img(240, 320, CV_8U, cv::Scalar(40));
  cv::rectangle(img, cv::Rect(60, 50, 150, 100), cv::Scalar(200), cv::FILLED);
  cv::line(img, {20, 220}, {300, 160}, cv::Scalar(160), 3);
  cv::Mat noise(img.size(), CV_8U);
  cv::RNG(11).fill(noise, cv::RNG::UNIFORM, 0, 12);
  img += noise;
  cv::Mat blurred;
  cv::GaussianBlur(img, blurred, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
  ElsedOptions no_blur;
  no_blur.gaussian_ksize = 0;
  Segments fused, reference;
  CreateElsed()->Detect(img, &fused);
  CreateElsed(no_blur)->Detect(blurred, &reference);
  ASSERT_GE(fused.size(), 5u);
  ASSERT_EQ(fused.size(), reference.size());
  for (size_t i = 0; i < fused.size(); ++i) {
    EXPECT_EQ(fused[i].x0, reference[i].x0) << i;
    EXPECT_EQ(fused[i].y0, reference[i].y0) << i;
    EXPECT_EQ(fused[i].x1, reference[i].x1) << i;
    EXPECT_EQ(fused[i].y1, reference[i].y1) << i;
    EXPECT_EQ(fused[i].score, reference[i].score) << i;
  }
}

// A ramp I = 3x has Sobel dx = 4 * (3 * 2) = 24 and dy = 0 away from the left
// and right columns: against a vertical line every pixel has |g . n| = 24 and
// is an inlier; against a line at 45 degrees |g . n| = 24 / sqrt(2) and the
// gradient is 45 degrees off the normal, far outside a 0.15 rad tolerance.
TEST(ElsedKernels, ValidationOfARampAgainstHandComputedValues) {
  cv::Mat ramp(20, 40, CV_8U);
  for (int y = 0; y < ramp.rows; ++y) {
    for (int x = 0; x < ramp.cols; ++x) ramp.at<uint8_t>(y, x) = static_cast<uint8_t>(3 * x);
  }
  internal::GradientPlanes planes;
  internal::ComputeGradients(ramp, 30, &planes);
  std::vector<int32_t> xs, ys;
  for (int y = 2; y < 18; ++y) {
    xs.push_back(20 + (y % 3) - 1);  // pixels within 1 px of the line x = 20
    ys.push_back(y);
  }
  const int n = static_cast<int>(xs.size());
  std::vector<double> abs_dot(xs.size());
  internal::ValidationLine vertical;
  vertical.cx = 20;
  vertical.cy = 10;
  vertical.nx = 1;
  vertical.ny = 0;
  vertical.tan_tolerance = std::tan(0.15);
  EXPECT_EQ(internal::ValidateOrientation(planes, xs.data(), ys.data(), n, vertical, abs_dot.data()), n);
  for (int k = 0; k < n; ++k) EXPECT_EQ(abs_dot[static_cast<size_t>(k)], 24.0) << k;
  internal::ValidationLine diagonal = vertical;
  diagonal.nx = diagonal.ny = std::sqrt(0.5);
  EXPECT_EQ(internal::ValidateOrientation(planes, xs.data(), ys.data(), n, diagonal, abs_dot.data()), 0);
  for (int k = 0; k < n; ++k) EXPECT_NEAR(abs_dot[static_cast<size_t>(k)], 24.0 * std::sqrt(0.5), 1e-9) << k;
}

// The dispatched kernel (AVX2 on CPUs that have it) gives the scalar path's
// counts and values bit for bit: random lines through a noise image's
// gradients, pixels up to 3 px off the line and outside the image (clamped
// projections), every count from 0 to 23 (the 4-wide loop's tails).
TEST(ElsedKernels, ValidationKernelEqualsTheScalarPathBitForBit) {
  cv::RNG rng(11);
  cv::Mat noise(61, 97, CV_8U), blurred;
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, blurred, cv::Size(5, 5), 1.0);
  internal::GradientPlanes planes;
  internal::ComputeGradients(blurred, 30, &planes);
  int compared = 0, with_inliers = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const double angle = rng.uniform(0.0, CV_PI);
    internal::ValidationLine line;
    line.cx = rng.uniform(-5.0, 101.0);
    line.cy = rng.uniform(-5.0, 65.0);
    line.nx = -std::sin(angle);
    line.ny = std::cos(angle);
    line.tan_tolerance = std::tan(rng.uniform(0.05, 0.6));
    const int n = trial % 24;
    std::vector<int32_t> xs, ys;
    for (int k = 0; k < n; ++k) {
      const double t = rng.uniform(-60.0, 60.0), off = rng.uniform(-3.0, 3.0);
      xs.push_back(static_cast<int32_t>(std::lround(line.cx + t * line.ny + off * line.nx)));
      ys.push_back(static_cast<int32_t>(std::lround(line.cy - t * line.nx + off * line.ny)));
    }
    std::vector<double> fast(static_cast<size_t>(n) + 1, -1.0), slow(static_cast<size_t>(n) + 1, -1.0);
    const int a = internal::ValidateOrientation(planes, xs.data(), ys.data(), n, line, fast.data());
    const int b = internal::ValidateOrientationScalar(planes, xs.data(), ys.data(), n, line, slow.data());
    ASSERT_EQ(a, b) << "trial " << trial;
    ASSERT_EQ(std::memcmp(fast.data(), slow.data(), fast.size() * sizeof(double)), 0) << "trial " << trial;
    EXPECT_EQ(fast[static_cast<size_t>(n)], -1.0) << "wrote past n, trial " << trial;
    compared += n;
    with_inliers += a > 0;
  }
  EXPECT_GT(compared, 4000);
  EXPECT_GT(with_inliers, 50);  // the inlier test is exercised, not only its rejections
}

// Test images for the anchor kernels: smoothed noise (few ties), rectangles
// (long runs of identical neighbourhoods, so the later criteria and the
// centre distance decide) and a centred square.
std::vector<cv::Mat> AnchorTestImages() {
  cv::Mat noise(97, 131, CV_8U);
  cv::RNG rng(12);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(7, 7), 2.0);
  cv::Mat boxes(90, 120, CV_8U, cv::Scalar(40));
  cv::rectangle(boxes, {20, 15}, {99, 74}, cv::Scalar(200), -1);
  cv::rectangle(boxes, {45, 35}, {74, 54}, cv::Scalar(90), -1);
  // Symmetric under 90-degree rotations about its centre: anchors tie in
  // fours on every criterion, so the input order decides.
  cv::Mat square(91, 91, CV_8U, cv::Scalar(30));
  cv::rectangle(square, {25, 25}, {65, 65}, cv::Scalar(220), -1);
  return {noise, boxes, square};
}

// FindAnchors against a direct reading of its contract: per row, on grid rows
// the horizontal-edge anchors at the grid columns then the vertical-edge ones
// at every column, on the other rows the horizontal-edge ones at the grid
// columns, each in ascending x.
TEST(ElsedKernels, AnchorsFollowTheDocumentedGridAndOrder) {
  for (const cv::Mat& image : AnchorTestImages()) {
    internal::GradientPlanes planes;
    internal::BlurRows scratch;
    internal::ComputeBlurredGradients(image, 30, &scratch, &planes);
    for (const int s : {1, 2, 3}) {
      const int threshold = 8, w = planes.width, h = planes.height, m = s * s;
      const int px = ((w - 1) / 2) % m, py = ((h - 1) / 2) % m;
      std::vector<int32_t> expected;
      auto g = [&](int x, int y) { return static_cast<int>(planes.g[static_cast<size_t>(y * w + x)]); };
      auto anchor = [&](int x, int y, bool* vertical) {
        *vertical = planes.vertical[static_cast<size_t>(y * w + x)] != 0;
        const int v = g(x, y);
        const int a = *vertical ? g(x - 1, y) : g(x, y - 1), b = *vertical ? g(x + 1, y) : g(x, y + 1);
        return v > 0 && v - a >= threshold && v - b >= threshold;
      };
      for (int y = 1; y < h - 1; ++y) {
        const bool grid_row = ((y - py) % m + m) % m == 0;
        bool vertical = false;
        for (int x = 1; x < w - 1; ++x) {
          if (((x - px) % m + m) % m == 0 && anchor(x, y, &vertical) && !vertical) expected.push_back(y * w + x);
        }
        if (!grid_row) continue;
        for (int x = 1; x < w - 1; ++x) {
          if (anchor(x, y, &vertical) && vertical) expected.push_back(y * w + x);
        }
      }
      ASSERT_FALSE(expected.empty());
      std::vector<uint8_t> flags;
      std::vector<int32_t> anchors;
      internal::FindAnchors(planes, threshold, s, &flags, &anchors);
      EXPECT_EQ(anchors, expected) << "scan interval " << s;
    }
  }
}

// The drawing order against std::stable_sort with the documented criteria,
// and ranking any subset of a gradient bucket (the detector ranks only the
// anchors still undrawn) gives that subset's order within the whole.
TEST(ElsedKernels, AnchorOrderIsTheDocumentedOneForEverySubsetOfABucket) {
  for (const cv::Mat& image : AnchorTestImages()) {
    internal::GradientPlanes planes;
    internal::BlurRows scratch;
    internal::ComputeBlurredGradients(image, 30, &scratch, &planes);
    std::vector<uint8_t> flags;
    std::vector<int32_t> anchors;
    internal::FindAnchors(planes, 8, 1, &flags, &anchors);
    ASSERT_GE(anchors.size(), 16u);
    const int w = planes.width, h = planes.height;
    auto g = [&](int32_t p) { return static_cast<int64_t>(planes.g[static_cast<size_t>(p)]); };
    auto key = [&](int32_t p) {
      const int64_t dx = planes.dx[static_cast<size_t>(p)], dy = planes.dy[static_cast<size_t>(p)];
      const int64_t x = p % w, y = p / w, cx = 2 * x - (w - 1), cy = 2 * y - (h - 1);
      return std::array<int64_t, 5>{-g(p),
                                    -(g(p - 1) + g(p + 1) + g(p - w) + g(p + w)),
                                    -((g(p - w - 1) + g(p - w + 1) + g(p + w - 1) + g(p + w + 1)) >> 5),
                                    -(dx * dx + dy * dy),
                                    cx * cx + cy * cy};
    };
    std::vector<int32_t> expected = anchors;
    std::stable_sort(expected.begin(), expected.end(), [&](int32_t l, int32_t r) { return key(l) < key(r); });
    internal::AnchorSortBuffers buffers;
    std::vector<int32_t> sorted = anchors;
    internal::SortAnchors(planes, &buffers, &sorted);
    EXPECT_EQ(sorted, expected);
    // Every second anchor of each bucket, ranked alone.
    std::vector<int32_t> bucketed = anchors;
    internal::BucketAnchors(planes, &buffers, &bucketed);
    std::vector<int32_t> subset_order;
    uint32_t lo = 0;
    std::vector<bool> kept(static_cast<size_t>(w * h), false);
    for (int b = 0; b < internal::kAnchorBuckets; ++b) {
      const uint32_t hi = buffers.bucket_end[static_cast<size_t>(b)];
      std::vector<int32_t> subset;
      for (uint32_t k = lo; k < hi; k += 2) subset.push_back(bucketed[k]);
      for (const int32_t p : subset) kept[static_cast<size_t>(p)] = true;
      internal::RankBucket(planes, &buffers, subset.data(), subset.size());
      subset_order.insert(subset_order.end(), subset.begin(), subset.end());
      lo = hi;
    }
    std::vector<int32_t> expected_subset;
    for (const int32_t p : expected) {
      if (kept[static_cast<size_t>(p)]) expected_subset.push_back(p);
    }
    EXPECT_EQ(subset_order, expected_subset);
  }
}

}  // namespace
}  // namespace lowvis
