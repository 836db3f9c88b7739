#include "lowvis/place/raw_pixels.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"

namespace lowvis {

void ComputeRawPixels(const cv::Mat& image, const RawPixelOptions& o, cv::Mat* descriptor) {
  LOWVIS_CHECK_ARG(o.size.width >= 1 && o.size.height >= 1, "size", "at least 1x1", o.size);
  LOWVIS_CHECK_ARG(o.patch >= 2, "patch", ">= 2", o.patch);
  const cv::Mat gray = ToGray8(image, "image");
  cv::Mat small;
  cv::resize(gray, small, o.size, 0, 0, cv::INTER_AREA);
  cv::Mat out(1, o.size.area(), CV_32F);
  float* d = out.ptr<float>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int py = 0; py < o.size.height; py += o.patch) {
    for (int px = 0; px < o.size.width; px += o.patch) {
      const int ph = std::min(o.patch, o.size.height - py), pw = std::min(o.patch, o.size.width - px);
      double sum = 0, sum2 = 0;
      for (int y = py; y < py + ph; ++y) {
        for (int x = px; x < px + pw; ++x) {
          const double v = small.at<uchar>(y, x);
          sum += v;
          sum2 += v * v;
        }
      }
      const double n = static_cast<double>(ph) * pw;
      const double mean = sum / n;
      const double sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
      for (int y = py; y < py + ph; ++y) {
        for (int x = px; x < px + pw; ++x) {
          float& v = d[y * o.size.width + x];
          if (sd < o.min_patch_std) {
            v = nan;
          } else {
            v = static_cast<float>(std::clamp((small.at<uchar>(y, x) - mean) / sd, -o.clip, o.clip));
          }
        }
      }
    }
  }
  *descriptor = out;
}

}  // namespace lowvis
