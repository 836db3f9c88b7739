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
    IntegrateRows(gray, 0, height, data.data());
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

  // Integrates image rows [y0, y1) into integral rows y0+1..y1, given `top`:
  // the final integral row y0 (stride entries; data.data() for y0 = 0, or
  // one built by TopRow from the column sums of the rows above).
  void IntegrateRows(const cv::Mat& gray, int y0, int y1, const uint32_t* top) {
    const uint32_t* above = top;
    for (int y = y0; y < y1; ++y) {
      const uint8_t* row = gray.ptr<uint8_t>(y);
      uint32_t* out = data.data() + static_cast<size_t>(y + 1) * stride;
      uint32_t acc = 0;
      out[0] = 0;
      for (int x = 0; x < width; ++x) {
        acc += row[x];
        out[x + 1] = above[x + 1] + acc;
      }
      above = out;
    }
  }

  // Per-column sums of image rows [y0, y1) over columns [x0, x1), into
  // sums[x0..x1) (modulo 2^32). Rows are added in 16-bit lanes, 257 at a
  // time (257 * 255 < 2^16), which the compiler vectorises.
  static void ColumnSums(const cv::Mat& gray, int y0, int y1, int x0, int x1, uint32_t* sums) {
    std::fill(sums + x0, sums + x1, 0u);
    uint16_t part[256];
    for (int xb = x0; xb < x1; xb += 256) {
      const int n = std::min(256, x1 - xb);
      for (int yb = y0; yb < y1; yb += 257) {
        std::fill(part, part + n, static_cast<uint16_t>(0));
        for (int y = yb; y < std::min(y1, yb + 257); ++y) {
          const uint8_t* row = gray.ptr<uint8_t>(y) + xb;
          for (int x = 0; x < n; ++x) part[x] = static_cast<uint16_t>(part[x] + row[x]);
        }
        for (int x = 0; x < n; ++x) sums[xb + x] += part[x];
      }
    }
  }

  // The integral row above a band from the column sums of every row above
  // it: top[0] = 0, top[x + 1] = sums[0] + ... + sums[x].
  static void TopRow(const uint32_t* sums, int width, uint32_t* top) {
    uint32_t acc = 0;
    top[0] = 0;
    for (int x = 0; x < width; ++x) {
      acc += sums[x];
      top[x + 1] = acc;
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
