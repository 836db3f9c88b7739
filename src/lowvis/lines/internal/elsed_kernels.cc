#include "lowvis/lines/internal/elsed_kernels.h"

#include <algorithm>
#include <cstdlib>

namespace lowvis::internal {

void GradientPlanes::Resize(int w, int h) {
  width = w;
  height = h;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  dx.resize(n);
  dy.resize(n);
  g.resize(n);
}

namespace {

// One row of the fused Sobel kernel. r0, r1, r2 are the rows above, at and
// below (already clamped). Columns 0 and w-1 replicate the border.
inline void GradientRow(const uint8_t* __restrict r0,
                        const uint8_t* __restrict r1,
                        const uint8_t* __restrict r2,
                        int w,
                        int16_t threshold,
                        int16_t* __restrict dx,
                        int16_t* __restrict dy,
                        int16_t* __restrict g) {
  auto at = [w](const uint8_t* r, int x) -> int { return r[std::clamp(x, 0, w - 1)]; };
  auto border = [&](int x) {
    const int gx = (at(r0, x + 1) - at(r0, x - 1)) + 2 * (at(r1, x + 1) - at(r1, x - 1)) +
                   (at(r2, x + 1) - at(r2, x - 1));
    const int gy = (at(r2, x - 1) + 2 * at(r2, x) + at(r2, x + 1)) -
                   (at(r0, x - 1) + 2 * at(r0, x) + at(r0, x + 1));
    const int m = std::abs(gx) + std::abs(gy);
    dx[x] = static_cast<int16_t>(gx);
    dy[x] = static_cast<int16_t>(gy);
    g[x] = static_cast<int16_t>(m >= threshold ? m : 0);
  };
  border(0);
  if (w == 1) return;
  // Interior: written for the auto-vectoriser (int16 lanes); rows never alias.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC ivdep
#endif
  for (int x = 1; x < w - 1; ++x) {
    const int16_t a0 = r0[x - 1], b0 = r0[x], c0 = r0[x + 1];
    const int16_t a1 = r1[x - 1], c1 = r1[x + 1];
    const int16_t a2 = r2[x - 1], b2 = r2[x], c2 = r2[x + 1];
    const int16_t gx = static_cast<int16_t>((c0 - a0) + 2 * (c1 - a1) + (c2 - a2));
    const int16_t gy = static_cast<int16_t>((a2 + 2 * b2 + c2) - (a0 + 2 * b0 + c0));
    const int16_t ax = gx < 0 ? static_cast<int16_t>(-gx) : gx;
    const int16_t ay = gy < 0 ? static_cast<int16_t>(-gy) : gy;
    const int16_t m = static_cast<int16_t>(ax + ay);
    dx[x] = gx;
    dy[x] = gy;
    g[x] = m >= threshold ? m : static_cast<int16_t>(0);
  }
  border(w - 1);
}

}  // namespace

void ComputeGradients(const cv::Mat& gray, int gradient_threshold, GradientPlanes* planes) {
  const int w = gray.cols;
  const int h = gray.rows;
  planes->Resize(w, h);
  const auto threshold = static_cast<int16_t>(std::clamp(gradient_threshold, 0, 32767));
  for (int y = 0; y < h; ++y) {
    const uint8_t* r0 = gray.ptr<uint8_t>(std::max(y - 1, 0));
    const uint8_t* r1 = gray.ptr<uint8_t>(y);
    const uint8_t* r2 = gray.ptr<uint8_t>(std::min(y + 1, h - 1));
    const size_t off = static_cast<size_t>(y) * static_cast<size_t>(w);
    GradientRow(r0, r1, r2, w, threshold, planes->dx.data() + off, planes->dy.data() + off,
                planes->g.data() + off);
  }
}

void FindAnchors(const GradientPlanes& planes,
                 int threshold,
                 int scan_interval,
                 std::vector<uint8_t>* row_flags,
                 std::vector<int32_t>* anchors) {
  const int w = planes.width;
  const int h = planes.height;
  const size_t start = anchors->size();
  if (w < 3 || h < 3) return;
  const int s = std::max(scan_interval, 1);
  const int16_t* g = planes.g.data();
  const int16_t* dx = planes.dx.data();
  const int16_t* dy = planes.dy.data();
  // The test is evaluated for every pixel of a scanned row in a branch-free,
  // vectorisable pass; the scan columns are then read from the row of flags.
  std::vector<uint8_t>& flags = *row_flags;
  flags.resize(static_cast<size_t>(w));
  uint8_t* f = flags.data();
  for (int th = std::max(threshold, 0);; th /= 2) {
    const auto t = static_cast<int16_t>(std::min(th, 32767));
    for (int y = 1; y < h - 1; y += s) {
      const int row = y * w;
      const int16_t* gc = g + row;
      const int16_t* gu = gc - w;
      const int16_t* gd = gc + w;
      const int16_t* ddx = dx + row;
      const int16_t* ddy = dy + row;
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC ivdep
#endif
      for (int x = 1; x < w - 1; ++x) {
        const int16_t v = gc[x];
        const int16_t l = gc[x - 1], r = gc[x + 1], u = gu[x], d = gd[x];
        const int16_t ex = ddx[x], ey = ddy[x];
        const int16_t ax = ex < 0 ? static_cast<int16_t>(-ex) : ex;
        const int16_t ay = ey < 0 ? static_cast<int16_t>(-ey) : ey;
        const bool vertical_edge = ax >= ay;
        const int16_t a = vertical_edge ? l : u;
        const int16_t b = vertical_edge ? r : d;
        const auto da = static_cast<int16_t>(v - a), db = static_cast<int16_t>(v - b);
        f[x] = static_cast<uint8_t>((v > 0) & (da >= t) & (db >= t));
      }
      for (int x = 1; x < w - 1; x += s) {
        if (f[x]) anchors->push_back(row + x);
      }
    }
    if (anchors->size() > start || th == 0) break;
  }
}

}  // namespace lowvis::internal
