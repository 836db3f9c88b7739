// uint32 integral images and exact box sums for the learned descriptors.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis::internal {

// (W+1) x (H+1) integral image: at(y, x) = sum of gray(0..y-1, 0..x-1) modulo
// 2^32. Any rectangle of fewer than 2^24 pixels has its exact sum as a
// difference of four entries.
struct Integral {
  std::vector<uint32_t> data;
  int width = 0, height = 0, stride = 0;  // image size; stride = width + 1

  void Compute(const cv::Mat& gray) {
    Prepare(gray);
    IntegrateRows(gray, 0, height, true);
  }

  // Sets the size and the zero top row; the rows are left to IntegrateRows.
  void Prepare(const cv::Mat& gray) {
    width = gray.cols;
    height = gray.rows;
    stride = width + 1;
    // Grows only (the buffer is reused); every entry is written by IntegrateRows.
    const size_t total = static_cast<size_t>(stride) * static_cast<size_t>(height + 1);
    if (data.size() < total) data.resize(total);
    std::fill(data.begin(), data.begin() + stride, 0u);
  }

  // Integrates image rows [y0, y1) into integral rows y0+1..y1. With
  // `continued` the rows build on integral row y0; without, the band is
  // integrated as if it started the image (AddToRows then adds what lies
  // above it).
  void IntegrateRows(const cv::Mat& gray, int y0, int y1, bool continued) {
    for (int y = y0; y < y1; ++y) {
      const uint8_t* row = gray.ptr<uint8_t>(y);
      uint32_t* out = data.data() + static_cast<size_t>(y + 1) * stride;
      uint32_t acc = 0;
      out[0] = 0;
      if (y == y0 && !continued) {
        for (int x = 0; x < width; ++x) {
          acc += row[x];
          out[x + 1] = acc;
        }
        continue;
      }
      const uint32_t* above = out - stride;
      for (int x = 0; x < width; ++x) {
        acc += row[x];
        out[x + 1] = above[x + 1] + acc;
      }
    }
  }

  // Adds `offset` (stride entries) to integral rows y0+1..y1.
  void AddToRows(const uint32_t* offset, int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      uint32_t* out = data.data() + static_cast<size_t>(y + 1) * stride;
      for (int x = 0; x < stride; ++x) out[x] += offset[x];
    }
  }

  // Sum over columns [x0, x1] and rows [y0, y1] (inclusive, inside the image).
  uint32_t Rect(int x0, int y0, int x1, int y1) const {
    const uint32_t* p0 = data.data() + static_cast<size_t>(y0) * stride;
    const uint32_t* p1 = data.data() + static_cast<size_t>(y1 + 1) * stride;
    return p1[x1 + 1] - p0[x1 + 1] - p1[x0] + p0[x0];
  }

  // Sum over the square of side 2R+1 centred at (X, Y) with coordinates
  // clamped to the image (replicated border); exact for any position.
  int64_t ClampedSquare(int X, int Y, int R) const {
    struct Seg {
      int a, b;
      int64_t mult;
    };
    auto split = [](int lo, int hi, int n, Seg* segs) {
      int count = 0;
      const int64_t below = static_cast<int64_t>(std::min(hi, -1)) - lo + 1;
      if (below > 0) segs[count++] = {0, 0, below};
      const int ma = std::max(lo, 0), mb = std::min(hi, n - 1);
      if (ma <= mb) segs[count++] = {ma, mb, 1};
      const int64_t above = static_cast<int64_t>(hi) - std::max(lo, n) + 1;
      if (above > 0) segs[count++] = {n - 1, n - 1, above};
      return count;
    };
    Seg sx[3], sy[3];
    const int nx = split(X - R, X + R, width, sx);
    const int ny = split(Y - R, Y + R, height, sy);
    int64_t sum = 0;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        sum += sx[i].mult * sy[j].mult * static_cast<int64_t>(Rect(sx[i].a, sy[j].a, sx[i].b, sy[j].b));
      }
    }
    return sum;
  }
};

}  // namespace lowvis::internal
