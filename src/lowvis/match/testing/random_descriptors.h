// Test helper: seeded random binary descriptors (uniform bytes), shared by
// the matcher, LSH, vocabulary and repository tests. Header-only, tests only.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "lowvis/core/rng.h"

namespace lowvis::test_util {

// rows x bytes CV_8UC1, each byte uniform in 0..255, drawn row-major from rng.
inline cv::Mat RandomBinary(int rows, int bytes, Rng& rng) {
  cv::Mat m(rows, bytes, CV_8UC1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < bytes; ++c) m.at<uchar>(r, c) = static_cast<uchar>(rng.UniformInt(0, 255));
  }
  return m;
}

inline cv::Mat RandomBinary(int rows, int bytes, uint64_t seed) {
  Rng rng(seed);
  return RandomBinary(rows, bytes, rng);
}

}  // namespace lowvis::test_util
