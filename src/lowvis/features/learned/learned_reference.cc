#include "lowvis/features/learned/learned_reference.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "lowvis/features/learned/hashsift.h"
#include "lowvis/features/learned/patch_geometry.h"

namespace lowvis::reference {

cv::Mat BoxDescriptors(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                       const BoxTable& table, double patch_scale) {
  cv::Mat out(static_cast<int>(keypoints.size()), table.bits / 8, CV_8U, cv::Scalar(0));
  auto pixel = [&](int x, int y) -> int64_t {
    x = std::min(std::max(x, 0), gray.cols - 1);
    y = std::min(std::max(y, 0), gray.rows - 1);
    return gray.at<uint8_t>(y, x);
  };
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const PatchFrame frame = MakePatchFrame(keypoints[i], patch_scale);
    for (int k = 0; k < table.bits; ++k) {
      const BoxFeature& f = table.features[static_cast<size_t>(k)];
      const int R = RoundCoord(frame.s * static_cast<float>(f.r));
      const float u1 = static_cast<float>(f.x1), v1 = static_cast<float>(f.y1);
      const float u2 = static_cast<float>(f.x2), v2 = static_cast<float>(f.y2);
      const int X1 = RoundCoord(frame.X(u1, v1)), Y1 = RoundCoord(frame.Y(u1, v1));
      const int X2 = RoundCoord(frame.X(u2, v2)), Y2 = RoundCoord(frame.Y(u2, v2));
      int64_t s1 = 0, s2 = 0;
      for (int dy = -R; dy <= R; ++dy) {
        for (int dx = -R; dx <= R; ++dx) {
          s1 += pixel(X1 + dx, Y1 + dy);
          s2 += pixel(X2 + dx, Y2 + dy);
        }
      }
      const double area = (2.0 * R + 1.0) * (2.0 * R + 1.0);
      if (static_cast<double>(s1 - s2) <= static_cast<double>(f.threshold) * area) {
        out.at<uint8_t>(static_cast<int>(i), k / 8) |= static_cast<uint8_t>(1u << (7 - k % 8));
      }
    }
  }
  return out;
}

std::vector<float> SiftHistogram(const cv::Mat& patch, float sigma) {
  const int n = kLearnedPatchSize;
  cv::Mat blurred = patch.clone();
  if (sigma > 0) cv::GaussianBlur(patch, blurred, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  std::vector<float> h(128, 0.0f);
  for (int y = 1; y < n - 1; ++y) {
    for (int x = 1; x < n - 1; ++x) {
      const float gx = blurred.at<float>(y, x + 1) - blurred.at<float>(y, x - 1);
      const float gy = blurred.at<float>(y - 1, x) - blurred.at<float>(y + 1, x);
      const float mag = std::sqrt(gx * gx + gy * gy);
      const float o = internal::FastAtan2(gy, gx) * (8.0f / 6.28318530718f);
      const int ob = static_cast<int>(o);
      const float fo = o - static_cast<float>(ob);
      const float dxc = static_cast<float>(x) - 15.5f, dyc = static_cast<float>(y) - 15.5f;
      const float w = mag * std::exp(-dxc * dxc / (2.0f * 16.0f * 16.0f)) * std::exp(-dyc * dyc / (2.0f * 16.0f * 16.0f));
      const float bx = (static_cast<float>(x) - 3.5f) / 8.0f, by = (static_cast<float>(y) - 3.5f) / 8.0f;
      const int ix = static_cast<int>(std::floor(bx)), iy = static_cast<int>(std::floor(by));
      const float fx = bx - std::floor(bx), fy = by - std::floor(by);
      for (int j = 0; j < 2; ++j) {
        const int cy = iy + j;
        if (cy < 0 || cy > 3) continue;
        const float wy = j == 0 ? w * (1.0f - fy) : w * fy;
        for (int i = 0; i < 2; ++i) {
          const int cx = ix + i;
          if (cx < 0 || cx > 3) continue;
          const float v = wy * (i == 0 ? 1.0f - fx : fx);
          h[static_cast<size_t>((cy * 4 + cx) * 8 + (ob % 8))] += v * (1.0f - fo);
          h[static_cast<size_t>((cy * 4 + cx) * 8 + ((ob + 1) % 8))] += v * fo;
        }
      }
    }
  }
  internal::NormalizeSift(h.data());
  return h;
}

cv::Mat HashSiftFromHistograms(const cv::Mat& histograms, const HashSiftTable& table) {
  cv::Mat out(histograms.rows, table.bits / 8, CV_8U, cv::Scalar(0));
  for (int i = 0; i < histograms.rows; ++i) {
    for (int k = 0; k < table.bits; ++k) {
      const float* w = table.weights.data() + static_cast<size_t>(k) * 129;
      float y = w[0];
      for (int j = 0; j < 128; ++j) y += w[j + 1] * histograms.at<float>(i, j);
      if (y > 0) out.at<uint8_t>(i, k / 8) |= static_cast<uint8_t>(1u << (7 - k % 8));
    }
  }
  return out;
}

}  // namespace lowvis::reference
