#include "lowvis/eval/sequences.h"

#include <filesystem>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/eval/homography_io.h"
#include "lowvis/eval/line_runs.h"
#include "lowvis/geometry/homography.h"

namespace lowvis {
namespace {
namespace fs = std::filesystem;

// A dark image with bright Gaussian blobs at known places.
cv::Mat Blobs(const std::vector<cv::Point2d>& centres, cv::Size size) {
  cv::Mat img(size, CV_32F, cv::Scalar(0));
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      float v = 0;
      for (const cv::Point2d& c : centres) {
        const double d2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
        v += static_cast<float>(220.0 * std::exp(-d2 / (2 * 3.0 * 3.0)));
      }
      img.at<float>(y, x) = v;
    }
  }
  cv::Mat out;
  img.convertTo(out, CV_8U);
  return out;
}

cv::Point2d Centroid(const cv::Mat& img, cv::Point2d around, double radius) {
  double sx = 0, sy = 0, s = 0;
  for (int y = std::max(0, static_cast<int>(around.y - radius)); y <= std::min(img.rows - 1, static_cast<int>(around.y + radius)); ++y) {
    for (int x = std::max(0, static_cast<int>(around.x - radius)); x <= std::min(img.cols - 1, static_cast<int>(around.x + radius)); ++x) {
      const double v = std::max(0, img.at<uchar>(y, x) - 20);
      sx += v * x;
      sy += v * y;
      s += v;
    }
  }
  return s > 0 ? cv::Point2d(sx / s, sy / s) : cv::Point2d(-1e9, -1e9);
}

TEST(MakeSequence, HomographiesMapTheReferenceIntoEachView) {
  const std::vector<cv::Point2d> centres = {{160, 120}, {200, 150}, {120, 100}, {180, 90}};
  const cv::Mat ref = Blobs(centres, {320, 240});
  SequenceOptions options;
  options.max_noise_sigma = 0;
  options.max_blur_sigma = 0;
  const Sequence seq = MakeSequence(ref, 5, options);
  ASSERT_EQ(seq.images.size(), 6u);
  for (size_t k = 1; k < 6; ++k) {
    for (const cv::Point2d& c : centres) {
      const cv::Point2d p = ApplyHomography(seq.H[k], c);
      if (p.x < 10 || p.y < 10 || p.x > 310 || p.y > 230) continue;
      const cv::Point2d found = Centroid(seq.images[k], p, 6);
      EXPECT_LT(cv::norm(found - p), 0.7) << "view " << k + 1 << " blob " << c;
    }
  }
  // Difficulty grows: the last view moves the corners more than the first.
  const double e2 = CornerError(seq.H[1], cv::Matx33d::eye(), ref.size());
  const double e6 = CornerError(seq.H[5], cv::Matx33d::eye(), ref.size());
  EXPECT_GT(e6, e2);
}

TEST(MakeSequence, DeterministicForASeed) {
  const cv::Mat ref = Blobs({{50, 50}}, {100, 80});
  const Sequence a = MakeSequence(ref, 11), b = MakeSequence(ref, 11), c = MakeSequence(ref, 12);
  for (size_t k = 0; k < a.images.size(); ++k) {
    EXPECT_EQ(cv::norm(a.images[k], b.images[k], cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(cv::Mat(a.H[k]), cv::Mat(b.H[k]), cv::NORM_INF), 0.0);
  }
  EXPECT_GT(cv::norm(cv::Mat(a.H[5]), cv::Mat(c.H[5]), cv::NORM_INF), 0.0);
  EXPECT_THROW(MakeSequence(cv::Mat(), 1), std::invalid_argument);
  EXPECT_THROW(MakeSequence(cv::Mat(10, 10, CV_32F), 1), std::invalid_argument);
}

TEST(WriteSequence, RoundTripsThroughTheHPatchesReaderAndRefusesToOverwrite) {
  const fs::path dir = fs::temp_directory_path() / ("lowvis_seq_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const cv::Mat ref = Blobs({{60, 40}, {30, 20}}, {120, 90});
  const Sequence seq = MakeSequence(ref, 3);
  WriteSequence((dir / "s1").string(), seq, false);
  const std::vector<HomographyPair> pairs = LoadHPatchesPairs(dir.string());
  ASSERT_EQ(pairs.size(), 5u);
  for (size_t k = 0; k < 5; ++k) {
    EXPECT_LT(cv::norm(cv::Mat(pairs[k].H), cv::Mat(seq.H[k + 1]), cv::NORM_INF), 1e-12);
    EXPECT_EQ(pairs[k].image2.size(), ref.size());
  }
  EXPECT_THROW(WriteSequence((dir / "s1").string(), seq, false), IoError);
  EXPECT_NO_THROW(WriteSequence((dir / "s1").string(), seq, true));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lowvis
