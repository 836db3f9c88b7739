// Test-only images for the features tests: a photograph of opencv-doc when
// installed, else a rendered texture (a note says so; with
// LOWVIS_REQUIRE_DATA=1 the missing photograph fails the test, as
// scripts/setup.sh installs opencv-doc). No data set needed.
#pragma once

#include <iostream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/rng.h"
#include "lowvis/eval/data_testing.h"

namespace lowvis::testing {

// A textured synthetic gray image: random filled rectangles and ellipses of
// random gray levels, lightly blurred, with noise.
inline cv::Mat RenderTexture(cv::Size size, uint64_t seed) {
  Rng rng(seed);
  cv::Mat img(size, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < 400; ++i) {
    const cv::Point c(rng.UniformInt(0, size.width - 1), rng.UniformInt(0, size.height - 1));
    const int a = rng.UniformInt(3, 30), b = rng.UniformInt(3, 30);
    const cv::Scalar v(rng.UniformInt(0, 255));
    if (rng.UniformInt(0, 1) == 0) {
      cv::rectangle(img, cv::Rect(c.x, c.y, a, b), v, cv::FILLED);
    } else {
      cv::ellipse(img, c, cv::Size(a, b), rng.Uniform(0, 180), 0, 360, v, cv::FILLED, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

// graf1.png of opencv-doc at half size (400 x 320), or RenderTexture(400 x 320).
inline cv::Mat TexturedImage() {
  const std::string path = "/usr/share/doc/opencv-doc/examples/data/graf1.png";
  cv::Mat img = PathExists(path) ? cv::imread(path, cv::IMREAD_GRAYSCALE) : cv::Mat();
  if (img.empty()) {
    if (DataRequired()) {
      ADD_FAILURE() << "LOWVIS_REQUIRE_DATA=1 and opencv-doc file missing: " << path
                    << " (apt install opencv-doc)";
    } else {
      static const bool noted = [&] {
        std::cout << "[ note ] " << path
                  << " not found (apt install opencv-doc): a rendered texture stands in\n";
        return true;
      }();
      (void)noted;
    }
    return RenderTexture(cv::Size(400, 320), 7);
  }
  cv::resize(img, img, cv::Size(400, 320), 0, 0, cv::INTER_AREA);
  return img;
}

}  // namespace lowvis::testing
