#include "lowvis/lines/internal/elsed_kernels.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "lowvis/core/cpu.h"

// The two image-wide passes are compiled twice, for AVX2 and for the
// baseline ISA, and the loader picks one for this CPU (GCC target_clones
// through an ifunc): the int16 loops then run 16 lanes wide instead of 8.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define LOWVIS_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define LOWVIS_AVX2_CLONES
#endif

namespace lowvis::internal {

void GradientPlanes::Resize(int w, int h) {
  width = w;
  height = h;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  dx.resize(n);
  dy.resize(n);
  g.resize(n);
  vertical.resize(n);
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
                        int16_t* __restrict g,
                        uint8_t* __restrict vertical) {
  auto at = [w](const uint8_t* r, int x) -> int { return r[std::clamp(x, 0, w - 1)]; };
  auto border = [&](int x) {
    const int gx = (at(r0, x + 1) - at(r0, x - 1)) + 2 * (at(r1, x + 1) - at(r1, x - 1)) +
                   (at(r2, x + 1) - at(r2, x - 1));
    const int gy =
        (at(r2, x - 1) + 2 * at(r2, x) + at(r2, x + 1)) - (at(r0, x - 1) + 2 * at(r0, x) + at(r0, x + 1));
    const int m = std::abs(gx) + std::abs(gy);
    dx[x] = static_cast<int16_t>(gx);
    dy[x] = static_cast<int16_t>(gy);
    g[x] = static_cast<int16_t>(m >= threshold ? m : 0);
    vertical[x] = static_cast<uint8_t>(IsVerticalEdge(gx, gy));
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
    const auto gx = static_cast<int16_t>((c0 - a0) + 2 * (c1 - a1) + (c2 - a2));
    const auto gy = static_cast<int16_t>((a2 + 2 * b2 + c2) - (a0 + 2 * b0 + c0));
    const int16_t ax = gx < 0 ? static_cast<int16_t>(-gx) : gx;
    const int16_t ay = gy < 0 ? static_cast<int16_t>(-gy) : gy;
    const auto m = static_cast<int16_t>(ax + ay);
    dx[x] = gx;
    dy[x] = gy;
    g[x] = m >= threshold ? m : static_cast<int16_t>(0);
    // IsVerticalEdge on the |gx|, |gy| above, in int16 lanes (calling it
    // recomputes them in int and vectorises worse: +2.5 % instructions).
    vertical[x] = static_cast<uint8_t>((ax > ay) | ((ax == ay) & ((gx ^ gy) >= 0)));
  }
  border(w - 1);
}

// Row y of the planes from the rows above, at and below it.
inline void GradientRowOfPlanes(const uint8_t* r0,
                                const uint8_t* r1,
                                const uint8_t* r2,
                                int y,
                                int16_t threshold,
                                GradientPlanes* planes) {
  const size_t off = static_cast<size_t>(y) * static_cast<size_t>(planes->width);
  GradientRow(r0,
              r1,
              r2,
              planes->width,
              threshold,
              planes->dx.data() + off,
              planes->dy.data() + off,
              planes->g.data() + off,
              planes->vertical.data() + off);
}

}  // namespace

LOWVIS_AVX2_CLONES void ComputeGradients(const cv::Mat& gray,
                                         int gradient_threshold,
                                         GradientPlanes* planes) {
  const int w = gray.cols;
  const int h = gray.rows;
  planes->Resize(w, h);
  if (w == 0 || h == 0) return;
  const auto threshold = static_cast<int16_t>(std::clamp(gradient_threshold, 0, 32767));
  for (int y = 0; y < h; ++y) {
    const auto* r0 = gray.ptr<uint8_t>(std::max(y - 1, 0));
    const auto* r1 = gray.ptr<uint8_t>(y);
    const auto* r2 = gray.ptr<uint8_t>(std::min(y + 1, h - 1));
    GradientRowOfPlanes(r0, r1, r2, y, threshold, planes);
  }
}

namespace {

// The vertical 5-tap pass of one blurred row: sums of 8-bit pixels times the
// kernel [14 62 104 62 14], at most 255 * 256, so exact in 16 bits.
inline void BlurColumns(const uint8_t* __restrict r0,
                        const uint8_t* __restrict r1,
                        const uint8_t* __restrict r2,
                        const uint8_t* __restrict r3,
                        const uint8_t* __restrict r4,
                        int w,
                        uint16_t* __restrict v) {
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC ivdep
#endif
  for (int x = 0; x < w; ++x) {
    v[x] = static_cast<uint16_t>(14 * (r0[x] + r4[x]) + 62 * (r1[x] + r3[x]) + 104 * r2[x]);
  }
}

// The horizontal pass over the column sums (v[-2..w+1], border entries
// replicated), rounded half up to 8 bits, in 16-bit lanes: with the sum
// s = sum k v = 256 q + r, where q = sum k (v >> 8) and r = sum k (v & 255)
// are each at most 255 * 256, (s + 32768) >> 16 = (q + 128 + (r >> 8)) >> 8,
// and q + (r >> 8) <= s / 256 <= 255 * 256.
inline void BlurRow(const uint16_t* __restrict v, int w, uint8_t* __restrict out) {
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC ivdep
#endif
  for (int x = 0; x < w; ++x) {
    const uint16_t a = v[x - 2], b = v[x - 1], c = v[x], d = v[x + 1], e = v[x + 2];
    const auto q =
        static_cast<uint16_t>(14 * ((a >> 8) + (e >> 8)) + 62 * ((b >> 8) + (d >> 8)) + 104 * (c >> 8));
    const auto r =
        static_cast<uint16_t>(14 * ((a & 255) + (e & 255)) + 62 * ((b & 255) + (d & 255)) + 104 * (c & 255));
    out[x] = static_cast<uint8_t>(static_cast<uint16_t>(q + 128 + (r >> 8)) >> 8);
  }
}

}  // namespace

LOWVIS_AVX2_CLONES void ComputeBlurredGradients(const cv::Mat& gray,
                                                int gradient_threshold,
                                                BlurRows* scratch,
                                                GradientPlanes* planes) {
  const int w = gray.cols;
  const int h = gray.rows;
  planes->Resize(w, h);
  if (w == 0 || h == 0) return;
  const auto threshold = static_cast<int16_t>(std::clamp(gradient_threshold, 0, 32767));
  scratch->columns.resize(static_cast<size_t>(w) + 4);
  scratch->rows.resize(3 * static_cast<size_t>(w));
  uint16_t* v = scratch->columns.data() + 2;
  auto source = [&](int y) { return gray.ptr<uint8_t>(std::clamp(y, 0, h - 1)); };
  auto ring = [&](int y) {
    return scratch->rows.data() + static_cast<size_t>(y % 3) * static_cast<size_t>(w);
  };
  auto blur = [&](int y) {  // blurred row y into its ring slot
    BlurColumns(source(y - 2), source(y - 1), source(y), source(y + 1), source(y + 2), w, v);
    v[-2] = v[-1] = v[0];
    v[w] = v[w + 1] = v[w - 1];
    BlurRow(v, w, ring(y));
  };
  blur(0);
  for (int y = 0; y < h; ++y) {
    if (y + 1 < h) blur(y + 1);  // the ring then holds rows y - 1, y and y + 1
    const uint8_t* r0 = ring(std::max(y - 1, 0));
    const uint8_t* r1 = ring(y);
    const uint8_t* r2 = ring(std::min(y + 1, h - 1));
    GradientRowOfPlanes(r0, r1, r2, y, threshold, planes);
  }
}

namespace {

// The smallest value >= lo congruent to phase modulo m.
inline int FirstOnGrid(int lo, int phase, int m) {
  const int r = ((lo - phase) % m + m) % m;
  return r == 0 ? lo : lo + (m - r);
}

}  // namespace

LOWVIS_AVX2_CLONES void FindAnchors(const GradientPlanes& planes,
                                    int threshold,
                                    int scan_interval,
                                    std::vector<uint8_t>* row_flags,
                                    std::vector<int32_t>* anchors) {
  const int w = planes.width;
  const int h = planes.height;
  const size_t start = anchors->size();
  if (w < 3 || h < 3) return;
  const int s = std::clamp(scan_interval, 1, 1024);
  const int m = s * s;  // spacing along an edge
  // Grid phases relative to the image centre, so the grid is symmetric under
  // 90-degree rotations of an image with odd width and height.
  const int px = ((w - 1) / 2) % m, py = ((h - 1) / 2) % m;
  const int x_first = FirstOnGrid(1, px, m);
  const int16_t* g = planes.g.data();
  const uint8_t* vertical = planes.vertical.data();
  std::vector<uint8_t>& flags = *row_flags;
  flags.resize(static_cast<size_t>(w));
  uint8_t* f = flags.data();
  for (int th = std::max(threshold, 0);; th /= 2) {
    const auto t = static_cast<int16_t>(std::min(th, 32767));
    for (int y = 1; y < h - 1; ++y) {
      const int row = y * w;
      const int16_t* gc = g + row;
      const int16_t* gu = gc - w;
      const int16_t* gd = gc + w;
      const uint8_t* vert = vertical + row;
      if ((y - py) % m != 0) {
        // Off the grid rows only horizontal-edge anchors at the grid columns
        // count: a reduced branch-free pass over the row (vectorised; cheaper
        // than a strided, branchy test at the grid columns).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC ivdep
#endif
        for (int x = 1; x < w - 1; ++x) {
          const int16_t v = gc[x];
          const bool vertical_edge = vert[x] != 0;
          const auto da = static_cast<int16_t>(v - gu[x]), db = static_cast<int16_t>(v - gd[x]);
          f[x] = static_cast<uint8_t>((v > 0) & (da >= t) & (db >= t) & !vertical_edge);
        }
        for (int x = x_first; x < w - 1; x += m) {
          if (f[x] == 1) anchors->push_back(row + x);
        }
        continue;
      }
      // Grid rows: the test for every pixel in a branch-free, vectorisable
      // pass (flag 1: anchor of a horizontal edge, 2: of a vertical edge).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC ivdep
#endif
      for (int x = 1; x < w - 1; ++x) {
        const int16_t v = gc[x];
        const int16_t l = gc[x - 1], r = gc[x + 1], u = gu[x], d = gd[x];
        const bool vertical_edge = vert[x] != 0;
        const int16_t a = vertical_edge ? l : u;
        const int16_t b = vertical_edge ? r : d;
        const auto da = static_cast<int16_t>(v - a), db = static_cast<int16_t>(v - b);
        const auto is_anchor = static_cast<uint8_t>((v > 0) & (da >= t) & (db >= t));
        f[x] = static_cast<uint8_t>(is_anchor + (is_anchor & static_cast<uint8_t>(vertical_edge)));
      }
      // Horizontal-edge anchors at the grid columns ...
      for (int x = x_first; x < w - 1; x += m) {
        if (f[x] == 1) anchors->push_back(row + x);
      }
      // ... and vertical-edge anchors at every column; the flags are mostly 0, so
      // they are skipped 8 at a time.
      int x = 1;
      for (; x + 8 <= w - 1; x += 8) {
        uint64_t word;
        std::memcpy(&word, f + x, sizeof(word));
        if ((word & 0x0202020202020202ull) == 0) continue;
        for (int k = 0; k < 8; ++k) {
          if (f[x + k] == 2) anchors->push_back(row + x + k);
        }
      }
      for (; x < w - 1; ++x) {
        if (f[x] == 2) anchors->push_back(row + x);
      }
    }
    if (anchors->size() > start || th == 0) break;
  }
}

void SortAnchors(const GradientPlanes& planes, AnchorSortBuffers* buffers, std::vector<int32_t>* anchors) {
  const size_t n = anchors->size();
  if (n < 2) return;
  const int w = planes.width;
  const int h = planes.height;
  const int16_t* g = planes.g.data();
  const int16_t* gx = planes.dx.data();
  const int16_t* gy = planes.dy.data();
  // Key, most significant first (all invariant under 90-degree rotations):
  // g (11 bits), the sum of g over the 4 neighbours (13), and the sum over
  // the 4 diagonal neighbours divided by 32 (8); sorted descending. Each
  // element is key << 32 | anchor, so one array is sorted.
  constexpr int kBits = 11;
  constexpr int kPasses = 3;  // 33 bits >= 32
  constexpr uint64_t kMask = (uint64_t{1} << kBits) - 1;
  std::vector<uint64_t>& items = buffers->keys;
  std::vector<uint64_t>& items_tmp = buffers->keys_tmp;
  std::vector<int32_t>& tmp = buffers->anchors_tmp;
  std::vector<uint32_t>& count = buffers->count;
  items.resize(n);
  items_tmp.resize(n);
  tmp.resize(n);
  count.assign(static_cast<size_t>(kPasses) << kBits, 0u);
  int32_t* a = anchors->data();
  for (size_t i = 0; i < n; ++i) {
    const int32_t p = a[i];
    const auto g0 = static_cast<uint32_t>(std::clamp<int>(g[p], 0, 2047));
    const auto s4 =
        static_cast<uint32_t>(std::clamp<int>(g[p - 1] + g[p + 1] + g[p - w] + g[p + w], 0, 8191));
    const auto d4 = static_cast<uint32_t>(
        std::clamp<int>(g[p - w - 1] + g[p - w + 1] + g[p + w - 1] + g[p + w + 1], 0, 8191) >> 5);
    const uint32_t key = ~((g0 << 21) | (s4 << 8) | d4);
    items[i] = (static_cast<uint64_t>(key) << 32) | static_cast<uint32_t>(p);
    for (int pass = 0; pass < kPasses; ++pass) {
      ++count[(static_cast<size_t>(pass) << kBits) + ((key >> (pass * kBits)) & kMask)];
    }
  }
  // Stable LSD radix sort on the key, so anchors with equal keys keep their
  // scan order.
  uint64_t* in = items.data();
  uint64_t* out = items_tmp.data();
  for (int pass = 0; pass < kPasses; ++pass) {
    uint32_t* c = count.data() + (static_cast<size_t>(pass) << kBits);
    const int shift = 32 + pass * kBits;
    uint32_t sum = 0;
    for (size_t b = 0; b <= kMask; ++b) {
      const uint32_t v = c[b];
      c[b] = sum;
      sum += v;
    }
    for (size_t i = 0; i < n; ++i) out[c[(in[i] >> shift) & kMask]++] = in[i];
    std::swap(in, out);
  }
  for (size_t i = 0; i < n; ++i) a[i] = static_cast<int32_t>(static_cast<uint32_t>(in[i]));
  // Anchors that are still tied (equal neighbourhoods: on clean synthetic
  // edges, or by chance) are ordered by descending dx^2+dy^2, then by
  // ascending distance to the image centre, which rotations by 90 degrees
  // about the centre (cv::rotate) keep. What is tied even then (in practice
  // only in images symmetric under the rotation) keeps the scan order.
  auto centre_key = [&](int32_t p) {
    const int row = RowOf(p, w);
    const int64_t cx = 2 * static_cast<int64_t>(p - row * w) - (w - 1);
    const int64_t cy = 2 * static_cast<int64_t>(row) - (h - 1);
    return static_cast<uint64_t>(cx * cx + cy * cy);
  };
  const uint64_t* sorted = in;
  std::vector<AnchorSortBuffers::Fine>& fine = buffers->fine;
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    while (j < n && (sorted[j] >> 32) == (sorted[i] >> 32)) ++j;
    if (j - i > 1) {
      fine.clear();
      for (size_t k = i; k < j; ++k) {
        const int32_t p = a[k];
        const auto l2 = static_cast<uint32_t>(gx[p] * gx[p] + gy[p] * gy[p]);
        fine.push_back({centre_key(p), l2, static_cast<uint32_t>(k - i)});
      }
      std::sort(
          fine.begin(), fine.end(), [](const AnchorSortBuffers::Fine& l, const AnchorSortBuffers::Fine& r) {
            if (l.l2 != r.l2) return l.l2 > r.l2;
            if (l.centre != r.centre) return l.centre < r.centre;
            return l.pos < r.pos;
          });
      for (size_t k = i; k < j; ++k) tmp[k] = a[i + fine[k - i].pos];
      std::copy(
          tmp.begin() + static_cast<std::ptrdiff_t>(i), tmp.begin() + static_cast<std::ptrdiff_t>(j), a + i);
    }
    i = j;
  }
}

int ValidateOrientationScalar(const GradientPlanes& planes,
                              const int32_t* x,
                              const int32_t* y,
                              int n,
                              const ValidationLine& line,
                              double* abs_dot) {
  const int w = planes.width, h = planes.height;
  int inliers = 0;
  for (int k = 0; k < n; ++k) {
    const double d = line.nx * (x[k] - line.cx) + line.ny * (y[k] - line.cy);
    const double qx = std::clamp(x[k] - d * line.nx, 0.0, static_cast<double>(w - 1));
    const double qy = std::clamp(y[k] - d * line.ny, 0.0, static_cast<double>(h - 1));
    double gx, gy;
    GradientAt(planes, qx, qy, &gx, &gy);
    const double dot = gx * line.nx + gy * line.ny;
    const double cross = gx * line.ny - gy * line.nx;
    abs_dot[k] = std::abs(dot);
    if ((gx != 0 || gy != 0) && std::abs(cross) <= line.tan_tolerance * std::abs(dot)) ++inliers;
  }
  return inliers;
}

int ValidateOrientation(const GradientPlanes& planes,
                        const int32_t* x,
                        const int32_t* y,
                        int n,
                        const ValidationLine& line,
                        double* abs_dot) {
  int done = 0, inliers = 0;
#ifdef LOWVIS_ELSED_X86_KERNELS
  static const bool avx2 = GetCpuFeatures().avx2;
  if (avx2 && n >= 4) {
    done = n & ~3;
    inliers = ValidateOrientationAvx2(
        planes.dx.data(), planes.dy.data(), planes.width, planes.height, x, y, done, line, abs_dot);
  }
#endif
  return inliers + ValidateOrientationScalar(planes, x + done, y + done, n - done, line, abs_dot + done);
}

}  // namespace lowvis::internal
