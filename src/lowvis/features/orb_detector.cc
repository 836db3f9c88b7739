#include "lowvis/features/orb_detector.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <queue>

#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/features/internal/fast.h"

namespace lowvis {
namespace {

using internal::FastCorner;

// Strict total order: higher score first, then raster order.
struct ByScore {
  bool operator()(const FastCorner& a, const FastCorner& b) const {
    if (a.score != b.score) return a.score > b.score;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  }
};

// A candidate with its Harris response.
struct Scored {
  float response;
  int x, y;
};
struct ByResponse {
  bool operator()(const Scored& a, const Scored& b) const {
    if (a.response != b.response) return a.response > b.response;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  }
};

// Keeps the `n` first elements of *v under `less` (unordered beyond that).
template <typename T, typename Less>
void KeepBest(std::vector<T>* v, size_t n, Less less) {
  if (v->size() <= n) return;
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(n), v->end(), less);
  v->resize(n);
}

// Harris response at (x, y) over a 7x7 block of 3x3 Sobel gradients; the
// pixel must be >= 4 px inside the image.
float HarrisResponse(const cv::Mat& img, int x, int y, double k) {
  constexpr int kHalf = 3;
  const size_t step = img.step[0];
  int64_t a = 0, b = 0, c = 0;
  for (int dy = -kHalf; dy <= kHalf; ++dy) {
    const uint8_t* r0 = img.ptr<uint8_t>(y + dy) + x;
    const uint8_t* rm = r0 - step;
    const uint8_t* rp = r0 + step;
    for (int dx = -kHalf; dx <= kHalf; ++dx) {
      const int gx = (rm[dx + 1] - rm[dx - 1]) + 2 * (r0[dx + 1] - r0[dx - 1]) +
                     (rp[dx + 1] - rp[dx - 1]);
      const int gy = (rp[dx - 1] + 2 * rp[dx] + rp[dx + 1]) - (rm[dx - 1] + 2 * rm[dx] + rm[dx + 1]);
      a += gx * gx;
      b += gy * gy;
      c += gx * gy;
    }
  }
  // Gradients in units of 4*block*255 so that responses do not depend on the
  // block size or the 8-bit range.
  const double norm = 1.0 / (4.0 * 7.0 * 255.0);
  const double n2 = norm * norm;
  const double da = static_cast<double>(a) * n2, db = static_cast<double>(b) * n2,
               dc = static_cast<double>(c) * n2;
  return static_cast<float>(da * db - dc * dc - k * (da + db) * (da + db));
}

// Half-widths of the rows of a digital disc of radius r: |u| <= umax[|v|].
std::vector<int> DiscHalfWidths(int r) {
  std::vector<int> umax(static_cast<size_t>(r) + 1);
  for (int v = 0; v <= r; ++v) {
    // x^2 + y^2 <= r (r + 1) ~ (r + 1/2)^2: the pixels whose centre is in the disc of radius r + 1/2.
    umax[static_cast<size_t>(v)] =
        static_cast<int>(std::floor(std::sqrt(static_cast<double>(r) * (r + 1) - v * v)));
  }
  return umax;
}

float AngleFromMoments(int64_t m10, int64_t m01) {
  double deg = std::atan2(static_cast<double>(m01), static_cast<double>(m10)) * (180.0 / CV_PI);
  if (deg < 0) deg += 360.0;
  float angle = static_cast<float>(deg);
  if (angle >= 360.f) angle = 0.f;
  return angle;
}

#if defined(__SSE2__)
// Per-row weights of the disc for radius <= 15: for row v, 32 int16 entries
// for u = -15..16: u inside the row (|u| <= umax[v]) else 0, and v / 0.
struct DiscWeights {
  std::vector<int16_t> u, v;  // (r + 1) x 32 each
};
DiscWeights MakeDiscWeights(const std::vector<int>& umax) {
  DiscWeights w;
  w.u.assign(umax.size() * 32, 0);
  w.v.assign(umax.size() * 32, 0);
  for (size_t v = 0; v < umax.size(); ++v) {
    for (int i = 0; i < 32; ++i) {
      const int u = i - 15;
      if (std::abs(u) <= umax[v]) {
        w.u[v * 32 + static_cast<size_t>(i)] = static_cast<int16_t>(u);
        w.v[v * 32 + static_cast<size_t>(i)] = static_cast<int16_t>(v);
      }
    }
  }
  return w;
}

// Moments with SSE2: reads columns x-15 .. x+16 (x + 16 < cols is required).
float CentroidAngleSse2(const cv::Mat& img, int x, int y, const std::vector<int>& umax,
                        const DiscWeights& w) {
  LOWVIS_DCHECK(x >= 15 && x + 16 < img.cols && umax.size() <= 16);
  const int r = static_cast<int>(umax.size()) - 1;
  const std::ptrdiff_t step = static_cast<std::ptrdiff_t>(img.step[0]);
  const uint8_t* centre = img.ptr<uint8_t>(y) + x - 15;
  const __m128i zero = _mm_setzero_si128();
  __m128i acc10 = zero, acc01 = zero;
  auto weights = [&w](int v, int i, bool u) {
    const int16_t* base = (u ? w.u.data() : w.v.data()) + static_cast<size_t>(v) * 32 + 8 * i;
    return _mm_loadu_si128(reinterpret_cast<const __m128i*>(base));
  };
  {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(centre));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(centre + 16));
    acc10 = _mm_add_epi32(acc10, _mm_madd_epi16(_mm_unpacklo_epi8(a, zero), weights(0, 0, true)));
    acc10 = _mm_add_epi32(acc10, _mm_madd_epi16(_mm_unpackhi_epi8(a, zero), weights(0, 1, true)));
    acc10 = _mm_add_epi32(acc10, _mm_madd_epi16(_mm_unpacklo_epi8(b, zero), weights(0, 2, true)));
    acc10 = _mm_add_epi32(acc10, _mm_madd_epi16(_mm_unpackhi_epi8(b, zero), weights(0, 3, true)));
  }
  for (int v = 1; v <= r; ++v) {
    const uint8_t* below = centre + v * step;
    const uint8_t* above = centre - v * step;
    for (int half = 0; half < 2; ++half) {
      const __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(below + 16 * half));
      const __m128i hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(above + 16 * half));
      const __m128i lo0 = _mm_unpacklo_epi8(lo, zero), lo1 = _mm_unpackhi_epi8(lo, zero);
      const __m128i hi0 = _mm_unpacklo_epi8(hi, zero), hi1 = _mm_unpackhi_epi8(hi, zero);
      acc10 = _mm_add_epi32(acc10, _mm_madd_epi16(_mm_add_epi16(lo0, hi0), weights(v, 2 * half, true)));
      acc10 = _mm_add_epi32(acc10, _mm_madd_epi16(_mm_add_epi16(lo1, hi1), weights(v, 2 * half + 1, true)));
      acc01 = _mm_add_epi32(acc01, _mm_madd_epi16(_mm_sub_epi16(lo0, hi0), weights(v, 2 * half, false)));
      acc01 = _mm_add_epi32(acc01, _mm_madd_epi16(_mm_sub_epi16(lo1, hi1), weights(v, 2 * half + 1, false)));
    }
  }
  alignas(16) int32_t s10[4], s01[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(s10), acc10);
  _mm_store_si128(reinterpret_cast<__m128i*>(s01), acc01);
  return AngleFromMoments(int64_t{s10[0]} + s10[1] + s10[2] + s10[3],
                          int64_t{s01[0]} + s01[1] + s01[2] + s01[3]);
}
#endif

float CentroidAngle(const cv::Mat& img, int x, int y, const std::vector<int>& umax) {
  const int r = static_cast<int>(umax.size()) - 1;
  const uint8_t* centre = img.ptr<uint8_t>(y) + x;
  const std::ptrdiff_t step = static_cast<std::ptrdiff_t>(img.step[0]);
  int64_t m10 = 0, m01 = 0;
  for (int u = -umax[0]; u <= umax[0]; ++u) m10 += u * centre[u];
  for (int v = 1; v <= r; ++v) {
    const uint8_t* below = centre + v * step;
    const uint8_t* above = centre - v * step;
    const int w = umax[static_cast<size_t>(v)];
    int row_sum_diff = 0;
    int64_t row_m10 = 0;
    for (int u = -w; u <= w; ++u) {
      const int lo = below[u], hi = above[u];
      row_sum_diff += lo - hi;
      row_m10 += u * (lo + hi);
    }
    m10 += row_m10;
    m01 += static_cast<int64_t>(v) * row_sum_diff;
  }
  return AngleFromMoments(m10, m01);
}

// Quadtree distribution (ORB-SLAM): splits the most populated node into four
// until there are at least `quota` non-empty nodes or no node has two corners,
// then keeps the best corner of each node (and the best `quota` of those).
void DistributeQuadtree(std::vector<FastCorner>* corners, cv::Rect region, size_t quota) {
  struct Node {
    float x0, y0, x1, y1;
    size_t begin, end;
  };
  if (corners->size() <= quota) return;
  std::vector<Node> nodes;
  nodes.reserve(quota + 8);
  auto& c = *corners;
  // Roots: about square, as many as the aspect ratio (at least one).
  const int roots = std::max(1, static_cast<int>(std::lround(static_cast<double>(region.width) /
                                                             std::max(1, region.height))));
  const float root_w = static_cast<float>(region.width) / static_cast<float>(roots);
  if (roots > 1) {
    // Group the corners by root (partitions, no sort).
    auto first = c.begin();
    for (int i = 0; i + 1 < roots; ++i) {
      const float x1 = static_cast<float>(region.x) + root_w * static_cast<float>(i + 1);
      first = std::partition(first, c.end(),
                             [x1](const FastCorner& p) { return static_cast<float>(p.x) < x1; });
    }
  }
  size_t start = 0;
  for (int i = 0; i < roots; ++i) {
    const float x0 = static_cast<float>(region.x) + root_w * static_cast<float>(i);
    const float x1 = i + 1 == roots ? std::numeric_limits<float>::max() : x0 + root_w;
    size_t end = start;
    while (end < c.size() && static_cast<float>(c[end].x) < x1) ++end;
    if (end > start) {
      nodes.push_back({x0, static_cast<float>(region.y), x0 + root_w,
                       static_cast<float>(region.y + region.height), start, end});
    }
    start = end;
  }
  // Max-heap of splittable nodes by population (ties: lower node index first).
  auto less = [&nodes](size_t a, size_t b) {
    const size_t na = nodes[a].end - nodes[a].begin, nb = nodes[b].end - nodes[b].begin;
    return na != nb ? na < nb : a > b;
  };
  std::priority_queue<size_t, std::vector<size_t>, decltype(less)> heap(less);
  std::vector<char> leaf(nodes.size(), 1);
  size_t leaves = nodes.size();
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].end - nodes[i].begin > 1) heap.push(i);
  }
  while (leaves < quota && !heap.empty()) {
    const size_t id = heap.top();
    heap.pop();
    const Node n = nodes[id];
    const float mx = 0.5f * (n.x0 + n.x1), my = 0.5f * (n.y0 + n.y1);
    auto first = c.begin() + static_cast<std::ptrdiff_t>(n.begin);
    auto last = c.begin() + static_cast<std::ptrdiff_t>(n.end);
    auto split_x = std::partition(first, last, [mx](const FastCorner& p) {
      return static_cast<float>(p.x) < mx;
    });
    auto split_l = std::partition(first, split_x, [my](const FastCorner& p) {
      return static_cast<float>(p.y) < my;
    });
    auto split_r = std::partition(split_x, last, [my](const FastCorner& p) {
      return static_cast<float>(p.y) < my;
    });
    const auto offset = [&c](std::vector<FastCorner>::iterator it) {
      return static_cast<size_t>(it - c.begin());
    };
    const Node children[4] = {{n.x0, n.y0, mx, my, n.begin, offset(split_l)},
                              {n.x0, my, mx, n.y1, offset(split_l), offset(split_x)},
                              {mx, n.y0, n.x1, my, offset(split_x), offset(split_r)},
                              {mx, my, n.x1, n.y1, offset(split_r), n.end}};
    leaf[id] = 0;
    --leaves;
    for (const Node& child : children) {
      if (child.end == child.begin) continue;
      nodes.push_back(child);
      leaf.push_back(1);
      ++leaves;
      if (child.end - child.begin > 1) heap.push(nodes.size() - 1);
    }
  }
  std::vector<FastCorner> best;
  best.reserve(leaves);
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!leaf[i]) continue;
    const auto first = c.begin() + static_cast<std::ptrdiff_t>(nodes[i].begin);
    const auto last = c.begin() + static_cast<std::ptrdiff_t>(nodes[i].end);
    best.push_back(*std::min_element(first, last, ByScore()));
  }
  KeepBest(&best, quota, ByScore());
  c.swap(best);
}

}  // namespace

OrbDetectorOptions OrbDefaultOptions(int max_features) {
  OrbDetectorOptions o;
  o.max_features = max_features;
  return o;
}

OrbDetectorOptions OrbGridOptions(int max_features) {
  OrbDetectorOptions o;
  o.max_features = max_features;
  o.grid = true;
  o.edge_threshold = 16;
  o.fast_threshold = 20;
  o.min_fast_threshold = 7;
  o.grid_cell = 30;
  return o;
}

OrbDetector::OrbDetector(const OrbDetectorOptions& options) : options_(options) {
  const OrbDetectorOptions& o = options_;
  LOWVIS_CHECK_ARG(o.max_features >= 1 && o.max_features <= (1 << 24), "max_features",
                   "1..16777216", o.max_features);
  LOWVIS_CHECK_ARG(o.levels >= 1 && o.levels <= 32, "levels", "1..32", o.levels);
  LOWVIS_CHECK_ARG(o.scale_factor > 1.0 && o.scale_factor <= 4.0, "scale_factor", "in (1, 4]",
                   o.scale_factor);
  LOWVIS_CHECK_ARG(o.fast_threshold >= 1 && o.fast_threshold <= 254, "fast_threshold", "1..254",
                   o.fast_threshold);
  LOWVIS_CHECK_ARG(o.min_fast_threshold >= 1 && o.min_fast_threshold <= o.fast_threshold,
                   "min_fast_threshold", "1..fast_threshold", o.min_fast_threshold);
  LOWVIS_CHECK_ARG(o.patch_size >= 7 && o.patch_size <= 127 && o.patch_size % 2 == 1, "patch_size",
                   "an odd number in 7..127", o.patch_size);
  LOWVIS_CHECK_ARG(o.edge_threshold >= o.patch_size / 2 + 1 && o.edge_threshold <= 1024,
                   "edge_threshold", "patch_size/2 + 1 .. 1024", o.edge_threshold);
  LOWVIS_CHECK_ARG(std::isfinite(o.harris_k), "harris_k", "a finite number", o.harris_k);
  LOWVIS_CHECK_ARG(o.grid_cell >= 8 && o.grid_cell <= 4096, "grid_cell", "8..4096", o.grid_cell);
  LOWVIS_CHECK_ARG(o.level_weight_exponent >= 0 && o.level_weight_exponent <= 4,
                   "level_weight_exponent", "0..4", o.level_weight_exponent);
  umax_ = DiscHalfWidths(o.patch_size / 2);
#if defined(__SSE2__)
  if (umax_.size() <= 16) {
    const DiscWeights w = MakeDiscWeights(umax_);
    disc_u_ = w.u;
    disc_v_ = w.v;
  }
#endif
}

void OrbDetector::Detect(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints) const {
  LOWVIS_CHECK_ARG(keypoints != nullptr, "keypoints", "a non-null pointer", "nullptr");
  keypoints->clear();
  if (image.empty()) return;
  const cv::Mat gray = ToGray8(image, "image");
  const OrbDetectorOptions& o = options_;
  const int edge = o.edge_threshold;
#if defined(__SSE2__)
  const DiscWeights disc{disc_u_, disc_v_};
#endif

  // Quotas per level.
  std::vector<double> weight(static_cast<size_t>(o.levels));
  double total = 0;
  for (int l = 0; l < o.levels; ++l) {
    weight[static_cast<size_t>(l)] = std::pow(o.scale_factor, -o.level_weight_exponent * l);
    total += weight[static_cast<size_t>(l)];
  }
  keypoints->reserve(static_cast<size_t>(o.max_features));

  // Per-thread scratch, reused across calls (Detect stays reentrant): the
  // pyramid levels keep their buffers while the image size does not change.
  struct Scratch {
    std::vector<cv::Mat> pyramid;
    std::vector<uint8_t> score_buffer;
    std::vector<FastCorner> corners;
    std::vector<Scored> scored;
    std::vector<int> cell_count;
  };
  thread_local Scratch scratch;
  scratch.pyramid.resize(std::max(scratch.pyramid.size(), static_cast<size_t>(o.levels)));
  if (scratch.score_buffer.size() < gray.total()) scratch.score_buffer.resize(gray.total());
  std::vector<FastCorner>& corners = scratch.corners;
  std::vector<Scored>& scored = scratch.scored;
  std::vector<int>& cell_count = scratch.cell_count;
  std::vector<uint8_t>& score_buffer = scratch.score_buffer;
  scored.clear();
  cv::Mat level = gray;
  double carried = 0;
  size_t assigned = 0;
  for (int l = 0; l < o.levels; ++l) {
    if (l > 0) {
      const double s = std::pow(o.scale_factor, l);
      const cv::Size size(static_cast<int>(std::lround(gray.cols / s)),
                          static_cast<int>(std::lround(gray.rows / s)));
      if (size.width < 2 * edge + 1 || size.height < 2 * edge + 1) break;
      cv::Mat& dst = scratch.pyramid[static_cast<size_t>(l)];
      cv::resize(level, dst, size, 0, 0, cv::INTER_LINEAR);
      level = dst;
    }
    if (level.cols < 2 * edge + 1 || level.rows < 2 * edge + 1) break;
    // This level's quota (the last level takes what is left).
    double want = o.max_features * weight[static_cast<size_t>(l)] / total + carried;
    size_t quota = l + 1 == o.levels
                       ? static_cast<size_t>(o.max_features) - assigned
                       : static_cast<size_t>(std::max(0.0, std::floor(want + 0.5)));
    quota = std::min(quota, static_cast<size_t>(o.max_features) - assigned);
    if (quota == 0) {
      carried = want;
      continue;
    }
    cv::Mat score_map(level.size(), CV_8UC1, score_buffer.data());
    std::memset(score_buffer.data(), 0, level.total());
    const cv::Rect region(edge, edge, level.cols - 2 * edge, level.rows - 2 * edge);
    corners.clear();
    internal::DetectFast9(level, region, o.fast_threshold, &score_map, &corners);
    corners.resize(internal::SuppressNonMax(score_map, &corners, 0, corners.size()));

    if (o.grid) {
      // Cells of about grid_cell px; empty cells are searched again at the
      // lower threshold.
      const int cols = std::max(1, region.width / o.grid_cell);
      const int rows = std::max(1, region.height / o.grid_cell);
      cell_count.assign(static_cast<size_t>(cols) * static_cast<size_t>(rows), 0);
      auto cell_x0 = [&](int i) { return region.x + static_cast<int>(static_cast<int64_t>(region.width) * i / cols); };
      auto cell_y0 = [&](int j) { return region.y + static_cast<int>(static_cast<int64_t>(region.height) * j / rows); };
      for (const FastCorner& p : corners) {
        const int i = std::min(cols - 1, static_cast<int>(static_cast<int64_t>(p.x - region.x) * cols / region.width));
        const int j = std::min(rows - 1, static_cast<int>(static_cast<int64_t>(p.y - region.y) * rows / region.height));
        ++cell_count[static_cast<size_t>(j) * static_cast<size_t>(cols) + static_cast<size_t>(i)];
      }
      if (o.min_fast_threshold < o.fast_threshold) {
        // Runs of horizontally adjacent empty cells are searched as one
        // rectangle (longer SIMD rows).
        for (int j = 0; j < rows; ++j) {
          const int* count = cell_count.data() + static_cast<size_t>(j) * static_cast<size_t>(cols);
          for (int i = 0; i < cols;) {
            if (count[i] > 0) {
              ++i;
              continue;
            }
            int end = i;
            while (end < cols && count[end] == 0) ++end;
            const cv::Rect cells(cell_x0(i), cell_y0(j), cell_x0(end) - cell_x0(i),
                                 cell_y0(j + 1) - cell_y0(j));
            const size_t first = corners.size();
            internal::DetectFast9(level, cells, o.min_fast_threshold, &score_map, &corners);
            corners.resize(internal::SuppressNonMax(score_map, &corners, first, corners.size()));
            i = end;
          }
        }
      }
      DistributeQuadtree(&corners, region, quota);
      std::sort(corners.begin(), corners.end(), ByScore());
      for (const FastCorner& p : corners) scored.push_back({static_cast<float>(p.score), p.x, p.y});
    } else {
      KeepBest(&corners, 2 * quota, ByScore());
      scored.clear();
      scored.reserve(corners.size());
      for (const FastCorner& p : corners) {
        scored.push_back({HarrisResponse(level, p.x, p.y, o.harris_k), p.x, p.y});
      }
      KeepBest(&scored, quota, ByResponse());
      std::sort(scored.begin(), scored.end(), ByResponse());
    }
    const float level_size =
        static_cast<float>(o.patch_size * std::pow(o.scale_factor, l));
    const double sx = static_cast<double>(gray.cols) / level.cols;
    const double sy = static_cast<double>(gray.rows) / level.rows;
    for (const Scored& p : scored) {
      cv::KeyPoint kp;
      kp.pt = cv::Point2f(static_cast<float>((p.x + 0.5) * sx - 0.5),
                          static_cast<float>((p.y + 0.5) * sy - 0.5));
      kp.size = level_size;
#if defined(__SSE2__)
      if (!disc_u_.empty() && p.x >= 15 && p.x + 16 < level.cols) {
        kp.angle = CentroidAngleSse2(level, p.x, p.y, umax_, disc);
      } else {
        kp.angle = CentroidAngle(level, p.x, p.y, umax_);
      }
#else
      kp.angle = CentroidAngle(level, p.x, p.y, umax_);
#endif
      kp.response = p.response;
      kp.octave = l;
      kp.class_id = -1;
      keypoints->push_back(kp);
    }
    assigned += scored.size();
    carried = std::max(0.0, want - static_cast<double>(scored.size()));
    scored.clear();
  }
}

float IntensityCentroidAngle(const cv::Mat& gray, int x, int y, int radius) {
  CheckGray8(gray, "gray");
  LOWVIS_CHECK_ARG(radius >= 1 && radius <= 1024, "radius", "1..1024", radius);
  LOWVIS_CHECK_ARG(x >= radius && y >= radius && x + radius < gray.cols && y + radius < gray.rows,
                   "(x, y)", "a disc of the radius inside the image",
                   cv::Point(x, y));
  return CentroidAngle(gray, x, y, DiscHalfWidths(radius));
}

}  // namespace lowvis
