#include "lowvis/eval/plot.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace lowvis {
namespace {

// Number of pixels within `tol` of colour c (per channel).
int CountColour(const cv::Mat& img, const cv::Scalar& c, int tol) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      n += std::abs(p[0] - c[0]) <= tol && std::abs(p[1] - c[1]) <= tol && std::abs(p[2] - c[2]) <= tol;
    }
  }
  return n;
}

PlotSpec TwoSeries() {
  PlotSpec spec;
  spec.title = "Horizon error CDF";
  spec.x_label = "horizon error";
  spec.y_label = "fraction of images";
  spec.series.push_back({"rising", {0, 0.1, 0.25}, {0, 0.8, 1}});
  spec.series.push_back({"flat", {0, 0.25}, {0.3, 0.3}});
  spec.x_min = 0;
  spec.x_max = 0.25;
  spec.y_min = 0;
  spec.y_max = 1;
  return spec;
}

TEST(RenderLinePlot, DrawsEverySeriesInItsColour) {
  const cv::Mat img = RenderLinePlot(TwoSeries());
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.cols, 800);
  EXPECT_EQ(img.rows, 600);
  EXPECT_GT(CountColour(img, PlotColour(0), 10), 400);
  EXPECT_GT(CountColour(img, PlotColour(1), 10), 400);
  EXPECT_EQ(CountColour(img, PlotColour(2), 10), 0);
  // Mostly white background, some black text and axes.
  EXPECT_GT(CountColour(img, cv::Scalar(255, 255, 255), 0), img.total() / 2);
  EXPECT_GT(CountColour(img, cv::Scalar(0, 0, 0), 40), 500);
  // Without series: still a valid image with axes; auto ranges.
  PlotSpec empty;
  empty.width = 300;
  empty.height = 200;
  const cv::Mat e = RenderLinePlot(empty);
  EXPECT_EQ(e.size(), cv::Size(300, 200));
  PlotSpec autos = TwoSeries();
  autos.x_min = autos.x_max = autos.y_min = autos.y_max = std::numeric_limits<double>::quiet_NaN();
  EXPECT_GT(CountColour(RenderLinePlot(autos), PlotColour(1), 10), 400);
}

TEST(RenderLinePlot, RejectsBadSpecs) {
  PlotSpec spec = TwoSeries();
  spec.series[0].y.pop_back();
  EXPECT_THROW(RenderLinePlot(spec), std::invalid_argument);
  spec = TwoSeries();
  spec.x_max = -1;
  EXPECT_THROW(RenderLinePlot(spec), std::invalid_argument);
  spec = TwoSeries();
  spec.width = 10;
  EXPECT_THROW(RenderLinePlot(spec), std::invalid_argument);
}

TEST(WritePlotPng, WritesAReadablePng) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "lowvis_plot_test.png").string();
  WritePlotPng(path, TwoSeries());
  const cv::Mat back = cv::imread(path);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.size(), cv::Size(800, 600));
  std::filesystem::remove(path);
  EXPECT_THROW(WritePlotPng("/nonexistent_dir_lowvis/x.png", TwoSeries()), std::exception);
}

}  // namespace
}  // namespace lowvis
