#include "lowvis/features/brief.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {

// Standard normal draw by Box-Muller on raw 64-bit engine output.
double StandardNormal(std::mt19937_64& engine) {
  constexpr double kTwoPow53 = 9007199254740992.0;
  const double u1 = (static_cast<double>(engine() >> 11) + 1.0) / kTwoPow53;  // (0, 1]
  const double u2 = static_cast<double>(engine() >> 11) / kTwoPow53;          // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * CV_PI * u2);
}

// Largest box radius in image pixels: a box of (2r+1)^2 <= 2^24 pixels has a
// sum below 2^32, so uint32 integral-image differences are exact.
constexpr int kMaxBoxRadius = 2047;
// Sample centres are clamped to this range before rounding.
constexpr double kMaxCoordinate = 1 << 29;

// floor(v + 0.5) for |v| <= 2^29 by truncation of a positive number (no libm
// call, the same result on every platform).
inline int RoundHalfUp(double v) {
  constexpr double kOffset = 1 << 30;
  return static_cast<int>(v + (kOffset + 0.5)) - (1 << 30);
}

// uint32 integral image, (rows+1) x (cols+1), row-major; wraps modulo 2^32.
void Integral(const cv::Mat& gray, std::vector<uint32_t>* sum) {
  const size_t w = static_cast<size_t>(gray.cols) + 1;
  sum->assign(w * (static_cast<size_t>(gray.rows) + 1), 0u);
  uint32_t* s = sum->data();
  for (int y = 0; y < gray.rows; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    const uint32_t* prev = s + static_cast<size_t>(y) * w;
    uint32_t* cur = s + static_cast<size_t>(y + 1) * w;
    uint32_t acc = 0;
    for (int x = 0; x < gray.cols; ++x) {
      acc += row[x];
      cur[x + 1] = prev[x + 1] + acc;
    }
  }
}

}  // namespace

BriefExtractor::BriefExtractor(const BriefOptions& options) : options_(options) {
  const BriefOptions& o = options_;
  LOWVIS_CHECK_ARG(o.bits == 128 || o.bits == 256 || o.bits == 512, "bits", "128, 256 or 512",
                   o.bits);
  LOWVIS_CHECK_ARG(o.patch_size >= 16 && o.patch_size <= 128, "patch_size", "16..128",
                   o.patch_size);
  LOWVIS_CHECK_ARG(o.box_radius >= 0 && o.box_radius <= o.patch_size / 4, "box_radius",
                   "0..patch_size/4", o.box_radius);
  LOWVIS_CHECK_ARG(std::isfinite(o.patch_scale) && o.patch_scale > 0 && o.patch_scale <= 100,
                   "patch_scale", "in (0, 100]", o.patch_scale);
  std::mt19937_64 engine(o.seed);
  const double sigma = o.patch_size / 5.0;
  const int limit = o.patch_size / 2 - 1 - o.box_radius;
  auto draw = [&](int* x, int* y) {
    for (;;) {
      const long px = std::lround(sigma * StandardNormal(engine));
      const long py = std::lround(sigma * StandardNormal(engine));
      if (std::labs(px) <= limit && std::labs(py) <= limit) {
        *x = static_cast<int>(px);
        *y = static_cast<int>(py);
        return;
      }
    }
  };
  pattern_.reserve(static_cast<size_t>(o.bits));
  while (pattern_.size() < static_cast<size_t>(o.bits)) {
    Test t{};
    draw(&t.x1, &t.y1);
    draw(&t.x2, &t.y2);
    if (t.x1 == t.x2 && t.y1 == t.y2) continue;
    extent_ = std::max({extent_, std::abs(t.x1), std::abs(t.y1), std::abs(t.x2), std::abs(t.y2)});
    pattern_.push_back(t);
  }
}

int BriefExtractor::Norm() const { return cv::NORM_HAMMING; }

void BriefExtractor::Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
                             cv::Mat* descriptors) const {
  const int bytes = DescriptorBytes();
  const cv::Mat gray = PrepareCompute(image, keypoints, descriptors, bytes, CV_8U);
  if (keypoints->empty()) return;
  std::vector<uint32_t> integral;
  Integral(gray, &integral);
  const size_t stride = static_cast<size_t>(gray.cols) + 1;
  const uint32_t* sum = integral.data();
  const int w = gray.cols, h = gray.rows;
  descriptors->create(static_cast<int>(keypoints->size()), bytes, CV_8U);
  const double canonical = options_.patch_size;
  for (size_t i = 0; i < keypoints->size(); ++i) {
    const cv::KeyPoint& kp = (*keypoints)[i];
    const double s = kp.size > 0 ? options_.patch_scale * kp.size / canonical : 1.0;
    double c = 1, sn = 0;
    if (options_.steered && kp.angle >= 0) {
      const double a = kp.angle * (CV_PI / 180.0);
      c = std::cos(a);
      sn = std::sin(a);
    }
    const int r = static_cast<int>(std::min<double>(kMaxBoxRadius, std::lround(s * options_.box_radius)));
    const double reach = s * extent_ * (options_.steered ? std::sqrt(2.0) : 1.0) + r + 1;
    const double px = kp.pt.x, py = kp.pt.y;
    const bool inside = px - reach >= 0 && py - reach >= 0 && px + reach <= w - 1 && py + reach <= h - 1;
    uint8_t* out = descriptors->ptr<uint8_t>(static_cast<int>(i));
    std::memset(out, 0, static_cast<size_t>(bytes));
    // Sample centre of canonical point (u, v).
    const double cu = s * c, su = s * sn;
    auto centre = [&](int u, int v, int* x, int* y) {
      const double fx = std::clamp(px + (cu * u - su * v), -kMaxCoordinate, kMaxCoordinate);
      const double fy = std::clamp(py + (su * u + cu * v), -kMaxCoordinate, kMaxCoordinate);
      *x = RoundHalfUp(fx);
      *y = RoundHalfUp(fy);
    };
    if (inside) {
      // Every box inside: sums of (2r+1)^2 pixels from four integral reads.
      const size_t side = static_cast<size_t>(2 * r + 1);
      const size_t down = side * stride;
      auto box = [&](int x, int y) {
        const uint32_t* p = sum + static_cast<size_t>(y - r) * stride + static_cast<size_t>(x - r);
        return p[down + side] - p[down] - p[side] + p[0];
      };
      if (su == 0.0) {
        // Unrotated: the sample columns and rows of the keypoint, computed
        // once per canonical coordinate (the same values as below).
        constexpr int kMax = 64;  // > extent_ (patch_size <= 128)
        int col[2 * kMax + 1];
        size_t row[2 * kMax + 1];
        for (int u = -extent_; u <= extent_; ++u) {
          col[u + kMax] = RoundHalfUp(px + cu * u) - r;
          row[u + kMax] = static_cast<size_t>(RoundHalfUp(py + cu * u) - r) * stride;
        }
        for (size_t k = 0; k < pattern_.size(); ++k) {
          const Test& t = pattern_[k];
          const uint32_t* a = sum + row[t.y1 + kMax] + static_cast<size_t>(col[t.x1 + kMax]);
          const uint32_t* b = sum + row[t.y2 + kMax] + static_cast<size_t>(col[t.x2 + kMax]);
          const uint32_t box_a = a[down + side] - a[down] - a[side] + a[0];
          const uint32_t box_b = b[down + side] - b[down] - b[side] + b[0];
          if (box_a < box_b) out[k / 8] |= static_cast<uint8_t>(0x80u >> (k % 8));
        }
        continue;
      }
      // (No clamping needed: every centre is within `reach` of pt.)
      for (size_t k = 0; k < pattern_.size(); ++k) {
        const Test& t = pattern_[k];
        const int ax = RoundHalfUp(px + (cu * t.x1 - su * t.y1));
        const int ay = RoundHalfUp(py + (su * t.x1 + cu * t.y1));
        const int bx = RoundHalfUp(px + (cu * t.x2 - su * t.y2));
        const int by = RoundHalfUp(py + (su * t.x2 + cu * t.y2));
        if (box(ax, ay) < box(bx, by)) out[k / 8] |= static_cast<uint8_t>(0x80u >> (k % 8));
      }
      continue;
    }
    // Near the border: boxes clipped to the image, compared by their means; a
    // box entirely outside collapses onto the nearest pixel.
    auto clipped_mean = [&](int x, int y) {
      const int x0 = std::clamp(x - r, 0, w - 1), x1 = std::clamp(x + r, 0, w - 1);
      const int y0 = std::clamp(y - r, 0, h - 1), y1 = std::clamp(y + r, 0, h - 1);
      const uint32_t* top = sum + static_cast<size_t>(y0) * stride;
      const uint32_t* bottom = sum + static_cast<size_t>(y1 + 1) * stride;
      const uint32_t total = bottom[x1 + 1] - bottom[x0] - top[x1 + 1] + top[x0];
      const double area = static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1);
      return static_cast<double>(total) / area;
    };
    for (size_t k = 0; k < pattern_.size(); ++k) {
      const Test& t = pattern_[k];
      int ax, ay, bx, by;
      centre(t.x1, t.y1, &ax, &ay);
      centre(t.x2, t.y2, &bx, &by);
      if (clipped_mean(ax, ay) < clipped_mean(bx, by)) {
        out[k / 8] |= static_cast<uint8_t>(0x80u >> (k % 8));
      }
    }
  }
}

}  // namespace lowvis
