#include "lowvis/lines/elsed.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/lines/internal/elsed_kernels.h"

namespace lowvis {

void ElsedOptions::Validate() const {
  LOWVIS_CHECK_ARG(gaussian_ksize <= 2 || gaussian_ksize % 2 == 1,
                   "ElsedOptions::gaussian_ksize",
                   "an odd size or <= 2 (no blur)",
                   gaussian_ksize);
  LOWVIS_CHECK_ARG(gaussian_ksize <= 99, "ElsedOptions::gaussian_ksize", "<= 99", gaussian_ksize);
  LOWVIS_CHECK_ARG(
      gaussian_ksize <= 2 || gaussian_sigma > 0, "ElsedOptions::gaussian_sigma", "> 0", gaussian_sigma);
  LOWVIS_CHECK_ARG(gradient_threshold >= 1 && gradient_threshold <= 2040,
                   "ElsedOptions::gradient_threshold",
                   "a value in [1, 2040]",
                   gradient_threshold);
  LOWVIS_CHECK_ARG(anchor_threshold >= 0, "ElsedOptions::anchor_threshold", ">= 0", anchor_threshold);
  LOWVIS_CHECK_ARG(scan_interval >= 1, "ElsedOptions::scan_interval", ">= 1", scan_interval);
  LOWVIS_CHECK_ARG(min_line_length >= 3, "ElsedOptions::min_line_length", ">= 3", min_line_length);
  LOWVIS_CHECK_ARG(line_fit_error_threshold > 0,
                   "ElsedOptions::line_fit_error_threshold",
                   "> 0",
                   line_fit_error_threshold);
  LOWVIS_CHECK_ARG(pixel_to_segment_distance > 0,
                   "ElsedOptions::pixel_to_segment_distance",
                   "> 0",
                   pixel_to_segment_distance);
  LOWVIS_CHECK_ARG(max_consecutive_outliers >= 0,
                   "ElsedOptions::max_consecutive_outliers",
                   ">= 0",
                   max_consecutive_outliers);
  LOWVIS_CHECK_ARG(window_slide >= 1 && window_slide < min_line_length,
                   "ElsedOptions::window_slide",
                   "a value in [1, min_line_length)",
                   window_slide);
  for (size_t i = 0; i < jump_lengths.size(); ++i) {
    LOWVIS_CHECK_ARG(jump_lengths[i] >= 1 && jump_lengths[i] <= 64,
                     "ElsedOptions::jump_lengths",
                     "values in [1, 64]",
                     jump_lengths[i]);
    LOWVIS_CHECK_ARG(i == 0 || jump_lengths[i] > jump_lengths[i - 1],
                     "ElsedOptions::jump_lengths",
                     "strictly ascending values",
                     jump_lengths[i]);
  }
  LOWVIS_CHECK_ARG(junction_eigenvalue_ratio >= 1,
                   "ElsedOptions::junction_eigenvalue_ratio",
                   ">= 1",
                   junction_eigenvalue_ratio);
  LOWVIS_CHECK_ARG(junction_angle_deg > 0 && junction_angle_deg < 90,
                   "ElsedOptions::junction_angle_deg",
                   "a value in (0, 90)",
                   junction_angle_deg);
  LOWVIS_CHECK_ARG(validation_threshold_rad > 0 && validation_threshold_rad < M_PI / 2,
                   "ElsedOptions::validation_threshold_rad",
                   "a value in (0, pi/2)",
                   validation_threshold_rad);
  LOWVIS_CHECK_ARG(validation_endpoint_skip >= 0,
                   "ElsedOptions::validation_endpoint_skip",
                   ">= 0",
                   validation_endpoint_skip);
  LOWVIS_CHECK_ARG(endpoint_extension_px >= 0 && endpoint_extension_px <= 64,
                   "ElsedOptions::endpoint_extension_px",
                   "a value in [0, 64]",
                   endpoint_extension_px);
}

ElsedOptions ElsedNoJumpsOptions() {
  ElsedOptions o;
  o.treat_junctions = false;
  o.jump_lengths.clear();
  return o;
}

namespace {

#if defined(__GNUC__)
#define LOWVIS_ELSED_INLINE inline __attribute__((always_inline))
#define LOWVIS_PREFETCH(address) __builtin_prefetch(address)
#else
#define LOWVIS_ELSED_INLINE inline
#define LOWVIS_PREFETCH(address) ((void)(address))
#endif

enum Dir : uint8_t { kRight = 0, kLeft = 1, kDown = 2, kUp = 3 };
inline Dir Opposite(Dir d) { return static_cast<Dir>(d ^ 1); }
// Per direction: the step straight ahead, and the axis the two diagonal
// candidates lie on beside it (the first one at minus, the second at plus).
constexpr int kAheadX[4] = {1, -1, 0, 0};
constexpr int kAheadY[4] = {0, 0, 1, -1};
constexpr int kSideX[4] = {0, 0, 1, 1};
constexpr int kSideY[4] = {1, 1, 0, 0};

// Pixel states in the drawing mask. An enum, not uint8_t: stores through an
// unsigned char may alias any object, so every mark written in the walk would
// force the compiler to reload the grower's and the detector's fields.
enum Mark : uint8_t {
  kFree = 0,     // not drawn
  kEdge = 1,     // drawn, not a segment inlier
  kSegment = 2,  // segment inlier
  kProbe = 3,    // temporarily held while a jump is tested
  kFrame = 4,    // the image's outer 1-pixel frame: never drawn
};
// Free for the side choice of Step(): the frame counts as undrawn there.
inline bool Undrawn(Mark m) { return (m & 3) == 0; }

struct Px {
  Px() = default;
  Px(int32_t x_, int32_t y_, Dir d) : x(x_), y(y_), dir(d) {}
  int32_t x, y;
  Dir dir;
};

// Appends p field by field: copying a Px that was just stored field by field
// reloads it in one 8-byte access, which stalls store-to-load forwarding.
#if defined(__GNUC__)
__attribute__((flatten))
#endif
inline void
Append(std::vector<Px>& v, const Px& p) {
  v.emplace_back(p.x, p.y, p.dir);
}

enum class StopReason { kBorder, kZeroGradient, kCollision };

// Incremental total-least-squares line over integer pixels; sums relative to an
// origin keep the int64 moments exact and small.
struct LineFit {
  int ox = 0, oy = 0;
  int64_t n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;

  void Reset(int x, int y) {
    ox = x;
    oy = y;
    n = sx = sy = sxx = sxy = syy = 0;
  }
  void Add(int x, int y) {
    const int64_t u = x - ox, v = y - oy;
    ++n;
    sx += u;
    sy += v;
    sxx += u * u;
    sxy += u * v;
    syy += v * v;
  }
  void Remove(int x, int y) {
    const int64_t u = x - ox, v = y - oy;
    --n;
    sx -= u;
    sy -= v;
    sxx -= u * u;
    sxy -= u * v;
    syy -= v * v;
  }
  // Centroid (relative to the origin) and central second moments a = var x,
  // b = cov xy, c = var y, with r = the half-difference of the eigenvalues.
  struct Central {
    double mx, my, a, b, c, r;
  };
  [[nodiscard]] Central Moments() const {
    Central m{};
    const double inv = 1.0 / static_cast<double>(n);
    m.mx = static_cast<double>(sx) * inv;
    m.my = static_cast<double>(sy) * inv;
    m.a = static_cast<double>(sxx) * inv - m.mx * m.mx;
    m.b = static_cast<double>(sxy) * inv - m.mx * m.my;
    m.c = static_cast<double>(syy) * inv - m.my * m.my;
    const double half = 0.5 * (m.a - m.c);
    m.r = std::sqrt(half * half + m.b * m.b);
    return m;
  }
  // True if the mean squared perpendicular residual (the smaller eigenvalue
  // of the scatter matrix, as Fit() returns it) is below t > 0. Decided on the
  // exact integer moments scaled by n^2, A = n^2 var x, B = n^2 cov xy,
  // C = n^2 var y: mse = ((A + C) - sqrt((A - C)^2 + 4 B^2)) / (2 n^2), so
  // mse < t iff (A + C) - 2 t n^2 < sqrt((A - C)^2 + 4 B^2), tested without a
  // division or a root (the walk asks this on every second window pixel).
  [[nodiscard]] bool MseBelow(double t) const {
    const int64_t a = n * sxx - sx * sx, b = n * sxy - sx * sy, c = n * syy - sy * sy;
    const double lhs = static_cast<double>(a + c) - 2.0 * t * static_cast<double>(n * n);
    if (lhs < 0) return true;
    const int64_t d = a - c;
    return lhs * lhs < static_cast<double>(d * d + 4 * b * b);
  }
  // Returns the mean squared perpendicular residual and the line through the
  // centroid (cx, cy) with unit normal (nx, ny).
  double Fit(double* cx, double* cy, double* nx, double* ny) const {
    const Central m = Moments();
    const double mx = m.mx, my = m.my, a = m.a, b = m.b, c = m.c, r = m.r;
    const double lmax = 0.5 * (a + c) + r;
    const double lmin = 0.5 * (a + c) - r;
    double vx, vy;
    if (a >= c) {
      vx = lmax - c;
      vy = b;
    } else {
      vx = b;
      vy = lmax - a;
    }
    const double norm = std::sqrt(vx * vx + vy * vy);
    if (norm < 1e-12) {
      vx = 1;
      vy = 0;
    } else {
      const double inv_norm = 1.0 / norm;
      vx *= inv_norm;
      vy *= inv_norm;
    }
    *nx = -vy;
    *ny = vx;
    *cx = mx + ox;
    *cy = my + oy;
    return std::max(lmin, 0.0);
  }
};

// The segment being grown while drawing.
struct Grower {
  bool has_line = false;
  bool on_front = false;    // pixels now extend the segment's start
  size_t start_offset = 0;  // chain pixels before the segment's first inlier
  LineFit fit;
  double cx = 0, cy = 0, nx = 0, ny = 1;
  std::vector<Px> window;  // chain pixels before the line exists
  size_t head = 0;         // first pixel of the current fitting window
  size_t fitted = 0;       // the fit holds window[head, fitted) (filled when the window is full)
  std::vector<Px> back;    // inliers in drawing order from the segment start
  std::vector<Px> front;   // inliers added at the start side, outward
  std::vector<Px> outliers;

  void Reset(int x, int y) {
    has_line = on_front = false;
    start_offset = 0;
    fit.Reset(x, y);
    window.clear();
    head = 0;
    fitted = 0;
    back.clear();
    front.clear();
    outliers.clear();
  }
  [[nodiscard]] size_t Inliers() const { return back.size() + front.size(); }
  [[nodiscard]] const Px& End() const {
    if (on_front) return front.empty() ? back.front() : front.back();
    return back.back();
  }
  [[nodiscard]] double Distance(int x, int y) const { return nx * (x - cx) + ny * (y - cy); }
  // True if p lies more than 1 px behind the current end along the line: the
  // walk turned back along a thick (e.g. 45 degree) edge. Such pixels are
  // outliers, so a segment never folds back over itself.
  [[nodiscard]] bool GoesBack(const Px& p) const {
    const Px& e = End();
    const double ux = -ny, uy = nx;
    const double te = ux * (e.x - cx) + uy * (e.y - cy);
    const double tp = ux * (p.x - cx) + uy * (p.y - cy);
    return te >= 0 ? tp < te - 1.0 : tp > te + 1.0;
  }
  void Refit() { fit.Fit(&cx, &cy, &nx, &ny); }
};

}  // namespace

struct ElsedDetector::Impl {
  explicit Impl(const ElsedOptions& o) : opt(o) {
    tan_validation = std::tan(o.validation_threshold_rad);
    cos_junction = std::cos(o.junction_angle_deg * M_PI / 180.0);
    jumps = o.treat_junctions && !o.jump_lengths.empty();
  }

  ElsedOptions opt;
  double tan_validation = 0;
  double cos_junction = 0;
  bool jumps = true;

  // Working buffers, reused across calls.
  cv::Mat blurred;
  internal::BlurRows blur_rows;
  internal::GradientPlanes grad;
  std::vector<Mark> marks;
  std::vector<int32_t> anchors;
  std::vector<int32_t> pending;  // the undrawn anchors of one gradient bucket
  std::vector<uint8_t> anchor_flags;
  internal::AnchorSortBuffers anchor_sort;
  std::vector<Px> stack;
  std::vector<Px> probe;
  std::vector<Px> seed;
  std::vector<int32_t> val_x, val_y;               // pixels the final validation tests
  std::vector<double> val_dot;                     // |gradient . normal| at their projections
  std::vector<std::pair<float, Segment>> ordered;  // (length, segment) while sorting the output
  Grower grower;
  Segments* out = nullptr;
  int w = 0, h = 0;
  int ahead_offset[4] = {1, -1, 0, 0};  // linear index step per direction (set per image)

  [[nodiscard]] int Index(int x, int y) const { return y * w + x; }

  // Moves (x, y, dir) to the next edge pixel (Edge Drawing's walk).
  bool Step(int* x, int* y, Dir* dir, StopReason* reason) const {
    const int16_t* g = grad.g.data();
    const int i = Index(*x, *y);
    const bool vertical_edge = grad.vertical[i] != 0;
    Dir d = *dir;
    // When the edge orientation turns, take the side whose three pixels ahead
    // hold the strongest undrawn one, so a thick diagonal ridge is not walked
    // back into the chain just drawn. Ties turn clockwise (right -> down,
    // down -> left, left -> up, up -> right), a rule that commutes with
    // 90-degree rotations.
    auto best_free = [&](int j0, int step) {
      int best = -1;
      for (int k = -1; k <= 1; ++k) {
        const int j = j0 + k * step;
        if (Undrawn(marks[j]) && g[j] > best) best = g[j];
      }
      return best;
    };
    if (vertical_edge && (d == kRight || d == kLeft)) {
      const int down = best_free(i + w, 1), up = best_free(i - w, 1);
      d = down > up ? kDown : up > down ? kUp : (d == kRight ? kDown : kUp);
    } else if (!vertical_edge && (d == kUp || d == kDown)) {
      const int right = best_free(i + 1, w), left = best_free(i - 1, w);
      d = right > left ? kRight : left > right ? kLeft : (d == kDown ? kLeft : kRight);
    }
    // The pixel straight ahead and the two diagonals beside it, as linear
    // indices (no multiplication per step); all three lie inside the image
    // because (x, y) keeps a 1-pixel margin.
    const int ahead = i + ahead_offset[d], side = d < kDown ? w : 1;
    const int gs = g[ahead], ga = g[ahead - side], gb = g[ahead + side];
    int j = ahead, gj = gs;
    int nx = *x + kAheadX[d], ny = *y + kAheadY[d];
    if (ga > gs && ga > gb) {
      j -= side;
      gj = ga;
      nx -= kSideX[d];
      ny -= kSideY[d];
    } else if (gb > gs && gb > ga) {
      j += side;
      gj = gb;
      nx += kSideX[d];
      ny += kSideY[d];
    }
    // The frame's marks stand for the test nx < 1 || ny < 1 || nx > w-2 ||
    // ny > h-2, in the same order of stop reasons.
    const Mark m = marks[j];
    if (m == kFrame) {
      *reason = StopReason::kBorder;
      return false;
    }
    if (gj == 0) {
      *reason = StopReason::kZeroGradient;
      return false;
    }
    if (m != kFree) {
      *reason = StopReason::kCollision;
      return false;
    }
    *x = nx;
    *y = ny;
    *dir = d;
    return true;
  }

  void AddInlier(Grower& gr, const Px& p) {
    marks[Index(p.x, p.y)] = kSegment;
    Append(gr.on_front ? gr.front : gr.back, p);
    gr.fit.Add(p.x, p.y);
    // The line is refitted after every inlier while the segment is short,
    // after every 2nd one up to 64 pixels and every 4th one beyond, where one
    // pixel moves it by less than 1/32 and 1/64 px; Finish() refits exactly.
    const int64_t n = gr.fit.n;
    if (n <= 24 || (n & (n <= 64 ? 1 : 3)) == 0) gr.Refit();
  }

  // Feeds a drawn pixel to the grower. Returns false when the segment must stop
  // (more than max_consecutive_outliers consecutive outliers).
  LOWVIS_ELSED_INLINE bool Add(Grower& gr, const Px& p) {
    if (!gr.has_line) {
      Append(gr.window, p);
      if (gr.window.size() - gr.head >= static_cast<size_t>(opt.min_line_length)) {
        // The window's pixels join the fit only once it is full: most chains
        // end before (exact integer sums, so the order does not matter).
        for (size_t k = gr.fitted; k < gr.window.size(); ++k) gr.fit.Add(gr.window[k].x, gr.window[k].y);
        gr.fitted = gr.window.size();
        // Most windows fail: the residual alone decides before the line is
        // computed.
        if (gr.fit.MseBelow(opt.line_fit_error_threshold)) {
          gr.has_line = true;
          gr.Refit();
          for (size_t k = gr.head; k < gr.window.size(); ++k) {
            marks[Index(gr.window[k].x, gr.window[k].y)] = kSegment;
            gr.back.push_back(gr.window[k]);
          }
          // Pixels the sliding window dropped before the fit succeeded are
          // taken back while they are inliers, so the segment starts where the
          // line does (e.g. right after a corner) rather than a few pixels on.
          size_t k = gr.head;
          while (k > 0) {
            const Px& q = gr.window[k - 1];
            if (marks[Index(q.x, q.y)] != kEdge ||
                std::abs(gr.Distance(q.x, q.y)) >= opt.pixel_to_segment_distance) {
              break;
            }
            marks[Index(q.x, q.y)] = kSegment;
            gr.front.push_back(q);
            gr.fit.Add(q.x, q.y);
            --k;
          }
          if (k < gr.head) gr.Refit();
          gr.start_offset = k;
        } else {
          for (int k = 0; k < opt.window_slide; ++k) {
            gr.fit.Remove(gr.window[gr.head].x, gr.window[gr.head].y);
            ++gr.head;
          }
        }
      }
      return true;
    }
    if (std::abs(gr.Distance(p.x, p.y)) < opt.pixel_to_segment_distance && !gr.GoesBack(p)) {
      gr.outliers.clear();
      AddInlier(gr, p);
      return true;
    }
    Append(gr.outliers, p);
    return gr.outliers.size() <= static_cast<size_t>(opt.max_consecutive_outliers);
  }

  void ReleaseOutliers(Grower& gr) {
    for (const Px& o : gr.outliers) marks[Index(o.x, o.y)] = kFree;
  }

  // Structure-tensor test of a jump region: the probe pixels and their
  // neighbours across the line must have one dominant gradient direction close
  // to the segment normal.
  [[nodiscard]] bool JunctionValid(const Grower& gr, bool mostly_horizontal) const {
    double sxx = 0, sxy = 0, syy = 0;
    for (const Px& p : probe) {
      for (int o = -1; o <= 1; ++o) {
        const int x = std::clamp(mostly_horizontal ? p.x : p.x + o, 0, w - 1);
        const int y = std::clamp(mostly_horizontal ? p.y + o : p.y, 0, h - 1);
        const double gx = grad.dx[Index(x, y)], gy = grad.dy[Index(x, y)];
        sxx += gx * gx;
        sxy += gx * gy;
        syy += gy * gy;
      }
    }
    const double half = 0.5 * (sxx - syy);
    const double r = std::sqrt(half * half + sxy * sxy);
    const double lmax = 0.5 * (sxx + syy) + r;
    const double lmin = 0.5 * (sxx + syy) - r;
    if (lmax <= 0 || lmax <= opt.junction_eigenvalue_ratio * std::max(lmin, 0.0)) return false;
    double vx, vy;
    if (sxx >= syy) {
      vx = lmax - syy;
      vy = sxy;
    } else {
      vx = sxy;
      vy = lmax - sxx;
    }
    const double norm = std::sqrt(vx * vx + vy * vy);
    if (norm <= 0) return false;
    return std::abs(vx * gr.nx + vy * gr.ny) / norm >= cos_junction;
  }

  // Tries to extend the segment over a discontinuity at its current end. On
  // success the segment has grown and (x, y, dir) is where drawing resumes.
  bool TryJump(Grower& gr, int* x, int* y, Dir* dir) {
    if (!gr.has_line) return false;
    const Px end = gr.End();
    const double d = gr.Distance(end.x, end.y);
    const double px = end.x - d * gr.nx, py = end.y - d * gr.ny;
    double ux = -gr.ny, uy = gr.nx;
    if (ux * (px - gr.cx) + uy * (py - gr.cy) < 0) {
      ux = -ux;
      uy = -uy;
    }
    // Exact diagonals: the rotation-equivariant rule of IsVerticalEdge.
    const bool mostly_horizontal =
        std::abs(ux) > std::abs(uy) || (std::abs(ux) == std::abs(uy) && ux * uy > 0);
    const Dir jump_dir = mostly_horizontal ? (ux > 0 ? kRight : kLeft) : (uy > 0 ? kDown : kUp);
    const size_t inliers = gr.Inliers();
    for (const int jump : opt.jump_lengths) {
      if (inliers <= static_cast<size_t>(jump)) continue;
      const double tx = px + jump * ux, ty = py + jump * uy;
      const int bx = static_cast<int>(std::floor(tx)), by = static_cast<int>(std::floor(ty));
      // The strongest pixel of the 2x2 block; ties go to the pixel nearest to
      // the line, then nearest to the target point (rotation-invariant).
      int lx = -1, ly = -1, best = 0;
      double best_line = 0, best_target = 0;
      for (int oy = 0; oy <= 1; ++oy) {
        for (int ox = 0; ox <= 1; ++ox) {
          const int qx = std::clamp(bx + ox, 1, w - 2), qy = std::clamp(by + oy, 1, h - 2);
          const int v = grad.g[Index(qx, qy)];
          if (v == 0 || v < best) continue;
          const double dl = std::abs(gr.Distance(qx, qy));
          const double dt = (qx - tx) * (qx - tx) + (qy - ty) * (qy - ty);
          if (v == best && (dl > best_line || (dl == best_line && dt >= best_target))) continue;
          best = v;
          lx = qx;
          ly = qy;
          best_line = dl;
          best_target = dt;
        }
      }
      if (best == 0 || marks[Index(lx, ly)] != kFree) continue;
      if (std::abs(gr.Distance(lx, ly)) >= opt.pixel_to_segment_distance) continue;
      // Draw `jump` pixels from the landing pixel; all must be line inliers.
      probe.clear();
      Append(probe, {lx, ly, jump_dir});
      marks[Index(lx, ly)] = kProbe;
      int cx = lx, cy = ly;
      Dir cd = jump_dir;
      bool ok = true;
      while (probe.size() < static_cast<size_t>(jump)) {
        StopReason reason;
        if (!Step(&cx, &cy, &cd, &reason) || std::abs(gr.Distance(cx, cy)) >= opt.pixel_to_segment_distance) {
          ok = false;
          break;
        }
        marks[Index(cx, cy)] = kProbe;
        Append(probe, {cx, cy, cd});
      }
      if (ok) ok = JunctionValid(gr, mostly_horizontal);
      if (!ok) {
        for (const Px& p : probe) marks[Index(p.x, p.y)] = kFree;
        continue;
      }
      // Accept: the free inlier pixels on the jump path, then the probe.
      AddJumpPath(gr, end.x, end.y, lx, ly, jump_dir);
      for (const Px& p : probe) AddInlier(gr, p);
      gr.outliers.clear();
      *x = probe.back().x;
      *y = probe.back().y;
      *dir = probe.back().dir;
      return true;
    }
    return false;
  }

  // The pixels of the digital line from (x0, y0) to (x1, y1), both excluded:
  // one per step along the major axis, rounding the minor coordinate. Unlike
  // Bresenham's error-term ties, this commutes with 90-degree rotations: an
  // exact half-way minor coordinate yields both pixels.
  void AddJumpPath(Grower& gr, int x0, int y0, int x1, int y1, Dir dir) {
    const int dx = x1 - x0, dy = y1 - y0;
    const bool x_major = std::abs(dx) >= std::abs(dy);
    const int n = x_major ? std::abs(dx) : std::abs(dy);
    const int minor = x_major ? dy : dx;
    auto accept = [&](int x, int y) {
      return marks[Index(x, y)] == kFree && std::abs(gr.Distance(x, y)) < opt.pixel_to_segment_distance;
    };
    for (int k = 1; k < n; ++k) {
      const int major = x_major ? (dx > 0 ? x0 + k : x0 - k) : (dy > 0 ? y0 + k : y0 - k);
      // minor offset = k * minor / n, as floor quotient q and remainder r in [0, n).
      const int num = k * minor;
      int q = num / n, r = num % n;
      if (r < 0) {
        q -= 1;
        r += n;
      }
      const int base = x_major ? y0 : x0;
      const int m0 = base + q + (2 * r > n ? 1 : 0);
      const int px0 = x_major ? major : m0, py0 = x_major ? m0 : major;
      if (2 * r != n) {
        if (accept(px0, py0)) AddInlier(gr, {px0, py0, dir});
        continue;
      }
      // Exactly half-way: both neighbours, tested against the same line.
      const int px1 = x_major ? major : m0 + 1, py1 = x_major ? m0 + 1 : major;
      const bool a0 = accept(px0, py0), a1 = accept(px1, py1);
      if (a0) AddInlier(gr, {px0, py0, dir});
      if (a1) AddInlier(gr, {px1, py1, dir});
    }
  }

  // Draws from (x, y) in direction dir, growing `gr`, until the chain ends.
  void Walk(Grower& gr, int x, int y, Dir dir) {
    // TryJump works on copies: x, y and dir are never address-taken, so they
    // stay in registers (stored to memory one by one and reloaded as one Px,
    // they stalled store-to-load forwarding on every pixel).
    auto jump = [&]() {
      int jx = x, jy = y;
      Dir jd = dir;
      if (!TryJump(gr, &jx, &jy, &jd)) return false;
      x = jx;
      y = jy;
      dir = jd;
      return true;
    };
    for (;;) {
      StopReason reason;
      if (!Step(&x, &y, &dir, &reason)) {
        ReleaseOutliers(gr);
        gr.outliers.clear();
        if (jumps && reason != StopReason::kBorder && jump()) continue;
        return;
      }
      marks[Index(x, y)] = kEdge;
      if (!Add(gr, {x, y, dir})) {
        ReleaseOutliers(gr);
        stack.push_back(gr.outliers.front());  // continue as plain Edge Drawing there
        gr.outliers.clear();
        if (jumps && jump()) continue;
        return;
      }
    }
  }

  // Final validation on gradient orientation; returns the salience score or
  // -1, and the mean |gradient . normal| over the tested pixels in `reference`.
  int ValidationScore(const Grower& gr, double* reference) {
    const size_t n = gr.Inliers();
    const size_t skip = std::min(static_cast<size_t>(opt.validation_endpoint_skip), n / 10);
    // The tested pixels in drawing order from the segment's start, then the
    // kernel (AVX2 where the CPU has it) on all of them at once.
    // Pixel k of that sequence is front[nf - 1 - k] for k < nf, else
    // back[k - nf]; the tested ones are k in [skip, n - skip).
    const size_t count = n > 2 * skip ? n - 2 * skip : 0;
    val_x.resize(count);
    val_y.resize(count);
    const size_t nf = gr.front.size(), end = skip + count;
    size_t i = 0;
    for (size_t k = skip; k < std::min(nf, end); ++k, ++i) {
      val_x[i] = gr.front[nf - 1 - k].x;
      val_y[i] = gr.front[nf - 1 - k].y;
    }
    for (size_t k = std::max(skip, nf); k < end; ++k, ++i) {
      val_x[i] = gr.back[k - nf].x;
      val_y[i] = gr.back[k - nf].y;
    }
    const int tested = static_cast<int>(count);
    val_dot.resize(val_x.size());
    internal::ValidationLine line;
    line.cx = gr.cx;
    line.cy = gr.cy;
    line.nx = gr.nx;
    line.ny = gr.ny;
    line.tan_tolerance = tan_validation;
    const int inliers =
        internal::ValidateOrientation(grad, val_x.data(), val_y.data(), tested, line, val_dot.data());
    const int outliers = tested - inliers;
    double sum_normal = 0;  // in the order of the pixels, as one pass would sum it
    for (const double v : val_dot) sum_normal += v;
    *reference = tested > 0 ? sum_normal / tested : 0;
    return inliers > outliers ? inliers : -1;
  }

  // |gradient . normal| at (x, y), bilinearly interpolated; 0 outside the image.
  [[nodiscard]] double NormalGradient(double x, double y, double nx, double ny) const {
    if (!(x >= 0 && y >= 0 && x <= w - 1 && y <= h - 1)) return 0;
    double gx, gy;
    internal::GradientAt(grad, x, y, &gx, &gy);
    return std::abs(gx * nx + gy * ny);
  }

  // Moves an endpoint outward along the segment (direction (dx, dy)) to where
  // the gradient across the line falls to half of `reference` (its typical
  // value along the segment), with linear interpolation between 0.25 px
  // samples. At a corner of a blurred step edge this half-height point is the
  // corner itself; the pixel chain stops 1-3 px short of it, where the
  // gradient orientation starts to turn. Endpoints only move outward.
  void ExtendEndpoint(const Grower& gr, double reference, float* x, float* y, double dx, double dy) const {
    const double len = std::sqrt(dx * dx + dy * dy);
    if (!(len > 0) || !(reference > 0)) return;
    const double ux = dx / len, uy = dy / len;
    const double half = 0.5 * reference;
    constexpr double kStep = 0.25;
    double t = 0;
    double v = NormalGradient(*x, *y, gr.nx, gr.ny);
    if (v < half) return;
    for (;;) {
      const double tn = t + kStep;
      if (tn > opt.endpoint_extension_px) break;
      const double vn = NormalGradient(*x + tn * ux, *y + tn * uy, gr.nx, gr.ny);
      if (vn < half) {
        t += kStep * (v - half) / (v - vn);
        break;
      }
      t = tn;
      v = vn;
    }
    *x = static_cast<float>(*x + t * ux);
    *y = static_cast<float>(*y + t * uy);
  }

  // Mean |gradient . normal| over the segment's inlier pixels.
  [[nodiscard]] double MeanNormalGradient(const Grower& gr) const {
    double sum = 0;
    for (const Px& p : gr.back) sum += NormalGradient(p.x, p.y, gr.nx, gr.ny);
    for (const Px& p : gr.front) sum += NormalGradient(p.x, p.y, gr.nx, gr.ny);
    const size_t n = gr.Inliers();
    return n > 0 ? sum / static_cast<double>(n) : 0;
  }

  // Before a segment is emitted, a jump is tried backwards at its start (its
  // front side was not drawn yet): a chain that began at a junction can still
  // bridge it.
  void JumpAtStartAndFinish(Grower& gr) {
    if (jumps && gr.has_line && !gr.on_front) {
      gr.on_front = true;
      gr.outliers.clear();
      int x = 0, y = 0;
      Dir d = kRight;
      if (TryJump(gr, &x, &y, &d)) Walk(gr, x, y, d);
    }
    Finish(gr);
  }

  void Finish(Grower& gr) {
    if (!gr.has_line) return;
    gr.Refit();
    const Px& first = gr.front.empty() ? gr.back.front() : gr.front.back();
    const Px& last = gr.back.back();
    const double d0 = gr.Distance(first.x, first.y), d1 = gr.Distance(last.x, last.y);
    Segment s;
    s.x0 = static_cast<float>(first.x - d0 * gr.nx);
    s.y0 = static_cast<float>(first.y - d0 * gr.ny);
    s.x1 = static_cast<float>(last.x - d1 * gr.nx);
    s.y1 = static_cast<float>(last.y - d1 * gr.ny);
    double reference = 0;
    if (opt.validate) {
      const int score = ValidationScore(gr, &reference);
      if (score < 0) return;
      s.score = static_cast<float>(score);
    } else if (opt.endpoint_extension_px > 0) {
      reference = MeanNormalGradient(gr);
    }
    if (opt.endpoint_extension_px > 0) {
      ExtendEndpoint(gr, reference, &s.x1, &s.y1, s.x1 - s.x0, s.y1 - s.y0);
      ExtendEndpoint(gr, reference, &s.x0, &s.y0, s.x0 - s.x1, s.y0 - s.y1);
    }
    const float length = s.Length();
    // Guard against degenerate (zero-length or non-finite) segments.
    if (!(length >= 1.0f) || !std::isfinite(length)) return;
    if (!opt.validate) s.score = length;
    out->push_back(s);
  }

  void DrainStack() {
    while (!stack.empty()) {
      const Px p = stack.back();
      stack.pop_back();
      const int i = Index(p.x, p.y);
      if (marks[i] != kFree || grad.g[i] == 0) continue;
      marks[i] = kEdge;
      grower.Reset(p.x, p.y);
      Add(grower, p);
      Walk(grower, p.x, p.y, p.dir);
      JumpAtStartAndFinish(grower);
    }
  }

  void DrawFromAnchor(int32_t a) {
    const int ay = internal::RowOf(a, w);  // exact, cheaper than idiv
    const int ax = a - ay * w;
    // The first direction follows the tangent (-dy, dx) (gradient turned by
    // 90 degrees) along the edge's axis, a choice that rotates with the image.
    const bool vertical_edge = grad.vertical[a] != 0;
    const Dir d1 = vertical_edge ? (grad.dx[a] > 0 ? kDown : kUp) : (grad.dy[a] > 0 ? kLeft : kRight);
    Grower& gr = grower;
    marks[a] = kEdge;
    gr.Reset(ax, ay);
    Add(gr, {ax, ay, d1});
    Walk(gr, ax, ay, d1);
    // The segment is continued through the anchor when it starts near it and
    // the anchor lies on its line.
    const bool spans_anchor = gr.has_line && gr.start_offset < static_cast<size_t>(opt.min_line_length) &&
                              std::abs(gr.Distance(ax, ay)) < opt.pixel_to_segment_distance;
    if (spans_anchor) {
      gr.on_front = true;
      Walk(gr, ax, ay, Opposite(d1));
      Finish(gr);
      DrainStack();
      return;
    }
    // Pixels next to the anchor that joined no segment seed the other side.
    seed.clear();
    const size_t limit = std::min(gr.window.size(), static_cast<size_t>(opt.min_line_length - 1));
    for (size_t k = 0; k < limit; ++k) {
      const Px& p = gr.window[k];
      if (marks[Index(p.x, p.y)] != kEdge) break;
      seed.push_back(p);
    }
    JumpAtStartAndFinish(gr);
    DrainStack();
    gr.Reset(ax, ay);
    for (auto it = seed.rbegin(); it != seed.rend(); ++it) {
      if (marks[Index(it->x, it->y)] == kEdge) Add(gr, *it);
    }
    Walk(gr, ax, ay, Opposite(d1));
    JumpAtStartAndFinish(gr);
    DrainStack();
  }

  void Run(const cv::Mat& image, Segments* segments) {
    segments->clear();
    const cv::Mat gray = ToGray8(image, "image");
    w = gray.cols;
    h = gray.rows;
    if (w < 3 || h < 3) return;
    ahead_offset[kDown] = w;
    ahead_offset[kUp] = -w;
    if (opt.gaussian_ksize == 5 && opt.gaussian_sigma == 1.0) {
      // The published defaults: blur and gradients fused, bit for bit the
      // general path below.
      internal::ComputeBlurredGradients(gray, opt.gradient_threshold, &blur_rows, &grad);
    } else if (opt.gaussian_ksize > 2) {
      cv::GaussianBlur(gray,
                       blurred,
                       cv::Size(opt.gaussian_ksize, opt.gaussian_ksize),
                       opt.gaussian_sigma,
                       opt.gaussian_sigma,
                       cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
      internal::ComputeGradients(blurred, opt.gradient_threshold, &grad);
    } else {
      internal::ComputeGradients(gray, opt.gradient_threshold, &grad);
    }
    marks.assign(static_cast<size_t>(w) * static_cast<size_t>(h), kFree);
    std::fill_n(marks.begin(), w, kFrame);
    std::fill_n(marks.end() - w, w, kFrame);
    for (int y = 1; y < h - 1; ++y) {
      marks[static_cast<size_t>(Index(0, y))] = kFrame;
      marks[static_cast<size_t>(Index(w - 1, y))] = kFrame;
    }
    anchors.clear();
    internal::FindAnchors(grad, opt.anchor_threshold, opt.scan_interval, &anchor_flags, &anchors);
    // Strongest anchors first (as in Edge Drawing), with a rotation-invariant
    // order, so that which anchor starts a chain does not depend on scan
    // order: grouped by gradient, and each group ranked when its turn comes,
    // among its anchors still undrawn then (the others would be skipped, so
    // their rank does not matter; most lie on an edge drawn before).
    internal::BucketAnchors(grad, &anchor_sort, &anchors);
    out = segments;
    stack.clear();
    // The anchors lie scattered over the image, so each one's mark and axis
    // are cache misses: fetched a few anchors ahead.
    constexpr size_t kPrefetchAhead = 4;
    const size_t total = anchors.size();
    pending.resize(total);
    uint32_t lo = 0;
    for (int b = 0; b < internal::kAnchorBuckets; ++b) {
      const uint32_t hi = anchor_sort.bucket_end[static_cast<size_t>(b)];
      if (hi == lo) continue;
      size_t count = 0;
      for (uint32_t k = lo; k < hi; ++k) {
        // Ahead across buckets: most buckets hold a few anchors.
        if (k + kPrefetchAhead < total) LOWVIS_PREFETCH(marks.data() + anchors[k + kPrefetchAhead]);
        const int32_t a = anchors[k];
        pending[count] = a;
        count += marks[a] == kFree;
      }
      lo = hi;
      internal::RankBucket(grad, &anchor_sort, pending.data(), count);
      for (size_t k = 0; k < count; ++k) {
        // (RankBucket has just read the gradients around these anchors.)
        if (k + kPrefetchAhead < count) LOWVIS_PREFETCH(grad.vertical.data() + pending[k + kPrefetchAhead]);
        const int32_t a = pending[k];
        if (marks[a] == kFree) DrawFromAnchor(a);
      }
    }
    out = nullptr;
    // Descending score, then length (computed once per segment, not per
    // comparison), then the coordinates.
    ordered.clear();
    for (const Segment& sg : *segments) ordered.emplace_back(sg.Length(), sg);
    std::sort(ordered.begin(), ordered.end(), [](const auto& lp, const auto& rp) {
      const Segment &l = lp.second, &r = rp.second;
      if (l.score != r.score) return l.score > r.score;
      if (lp.first != rp.first) return lp.first > rp.first;
      if (l.x0 != r.x0) return l.x0 < r.x0;
      if (l.y0 != r.y0) return l.y0 < r.y0;
      if (l.x1 != r.x1) return l.x1 < r.x1;
      return l.y1 < r.y1;
    });
    for (size_t k = 0; k < ordered.size(); ++k) (*segments)[k] = ordered[k].second;
  }
};

ElsedDetector::ElsedDetector(const ElsedOptions& options) {
  options.Validate();
  impl_ = std::make_unique<Impl>(options);
}

ElsedDetector::~ElsedDetector() = default;

std::string ElsedDetector::Name() const { return impl_->jumps ? "elsed" : "elsed-nj"; }

void ElsedDetector::Detect(const cv::Mat& image, Segments* segments) {
  LOWVIS_CHECK_ARG(segments != nullptr, "segments", "a non-null output vector", "nullptr");
  impl_->Run(image, segments);
}

const ElsedOptions& ElsedDetector::options() const { return impl_->opt; }

std::unique_ptr<ElsedDetector> CreateElsed(const ElsedOptions& options) {
  return std::make_unique<ElsedDetector>(options);
}

}  // namespace lowvis
