// The 640x480 test image shared by the Google benchmarks: YorkUrban P1020177
// (under LOWVIS_DATA), else opencv-doc's building.jpg resized, else a seeded
// synthetic scene of rectangles, so that the benchmarks always run.
#pragma once

#include <string>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/eval/data.h"

namespace lowvis::bench {

inline const cv::Mat& TestImage() {
  static const cv::Mat image = [] {
    const std::string york = lowvis::DataRoot() + "/yorkurban/P1020177/P1020177.jpg";
    cv::Mat m = cv::imread(york, cv::IMREAD_GRAYSCALE);
    if (m.empty()) {
      m = cv::imread("/usr/share/doc/opencv-doc/examples/data/building.jpg", cv::IMREAD_GRAYSCALE);
      if (!m.empty()) cv::resize(m, m, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
    }
    if (m.empty()) {
      m = cv::Mat(480, 640, CV_8UC1, cv::Scalar(30));
      cv::RNG rng(1);
      for (int i = 0; i < 200; ++i) {
        cv::rectangle(m, {rng.uniform(0, 640), rng.uniform(0, 480)}, {rng.uniform(0, 640), rng.uniform(0, 480)},
                      cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
      }
    }
    return m;
  }();
  return image;
}

}  // namespace lowvis::bench
