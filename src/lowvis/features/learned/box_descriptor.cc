#include "lowvis/features/learned/box_descriptor.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <vector>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/features/learned/internal/integral.h"
#include "lowvis/features/learned/patch_geometry.h"

namespace lowvis {
namespace {

void CheckTable(const BoxTable& table) {
  LOWVIS_CHECK_ARG(table.bits == 256 || table.bits == 512, "table.bits", "256 or 512", table.bits);
  LOWVIS_CHECK_ARG(static_cast<int>(table.features.size()) == table.bits, "table.features",
                   std::to_string(table.bits) + " features", table.features.size());
}

// The table in structure-of-arrays form for the fast path.
struct PreparedTable {
  std::vector<float> du1, dv1, du2, dv2;  // canonical coordinate - 15.5
  std::vector<uint8_t> r;
  std::vector<double> threshold;
  explicit PreparedTable(const BoxTable& t) {
    for (const BoxFeature& f : t.features) {
      du1.push_back(static_cast<float>(f.x1) - 15.5f);
      dv1.push_back(static_cast<float>(f.y1) - 15.5f);
      du2.push_back(static_cast<float>(f.x2) - 15.5f);
      dv2.push_back(static_cast<float>(f.y2) - 15.5f);
      r.push_back(static_cast<uint8_t>(f.r));
      threshold.push_back(static_cast<double>(f.threshold));
    }
  }
};

// Integer thresholds per set of scaled radii R(1..7).
class ThresholdCache {
 public:
  const int32_t* Get(const int* radius, const PreparedTable& p) {
    for (Entry& e : entries_) {
      if (std::equal(radius + 1, radius + 8, e.radius)) return e.t.data();
    }
    if (entries_.size() >= 16) entries_.erase(entries_.begin());
    Entry e;
    std::copy(radius + 1, radius + 8, e.radius);
    e.t.resize(p.r.size());
    for (size_t k = 0; k < p.r.size(); ++k) {
      const double side = 2.0 * radius[p.r[k]] + 1.0;
      // Exact product (float threshold x area < 2^53); |S1 - S2| < 2^31.
      const double v = std::floor(p.threshold[k] * side * side);
      e.t[k] = static_cast<int32_t>(std::min(std::max(v, -2147483648.0), 2147483647.0));
    }
    entries_.push_back(std::move(e));
    return entries_.back().t.data();
  }

 private:
  struct Entry {
    int radius[7];
    std::vector<int32_t> t;
  };
  std::vector<Entry> entries_;
};

// Describes one keypoint into `out` (bits/8 bytes).
void DescribeKeypoint(const internal::Integral& integral, const cv::KeyPoint& kp,
                      const BoxTable& table, const PreparedTable& prepared, double patch_scale,
                      ThresholdCache* cache, uint8_t* out) {
  const PatchFrame frame = MakePatchFrame(kp, patch_scale);
  int radius[8];
  double area[8];
  for (int r = 0; r <= 7; ++r) {
    radius[r] = RoundCoord(frame.s * static_cast<float>(r));
    const double side = 2.0 * radius[r] + 1.0;
    area[r] = side * side;
  }
  // Conservative extent of every box (centres are within 14.5 canonical px of
  // the centre, rounding adds at most 0.5).
  const float ext = (std::fabs(frame.a) + std::fabs(frame.b)) * 14.5f +
                    static_cast<float>(radius[7]) + 1.0f;
  const bool inside = frame.cx - ext >= 0 && frame.cy - ext >= 0 &&
                      frame.cx + ext <= static_cast<float>(integral.width - 1) &&
                      frame.cy + ext <= static_cast<float>(integral.height - 1);
  const int bytes = table.bits / 8;
  const BoxFeature* f = table.features.data();
  if (inside) {
    const uint32_t* I = integral.data.data();
    const int st = integral.stride;
    // Pass 1 (vectorised): rounded box centres. Inside the image every
    // coordinate is >= 0, so truncation of x + 0.5 is floor(x + 0.5) =
    // RoundCoord(x); the float operations are PatchFrame's.
    alignas(16) int32_t C1[512], C2[512];  // integral index of each box centre
    const int nb = table.bits;
    const float cx = frame.cx, cy = frame.cy, fa = frame.a, fb = frame.b;
    const float* du1 = prepared.du1.data();
    const float* dv1 = prepared.dv1.data();
    const float* du2 = prepared.du2.data();
    const float* dv2 = prepared.dv2.data();
    for (int k = 0; k < nb; ++k) {
      const int32_t x1 = static_cast<int32_t>(((cx + fa * du1[k]) - fb * dv1[k]) + 0.5f);
      const int32_t y1 = static_cast<int32_t>(((cy + fb * du1[k]) + fa * dv1[k]) + 0.5f);
      const int32_t x2 = static_cast<int32_t>(((cx + fa * du2[k]) - fb * dv2[k]) + 0.5f);
      const int32_t y2 = static_cast<int32_t>(((cy + fb * du2[k]) + fa * dv2[k]) + 0.5f);
      C1[k] = y1 * st + x1;
      C2[k] = y2 * st + x2;
    }
    // Corner offsets of a square of radius R about a centre index:
    // sum = I[c + o3] - I[c + o1] - I[c + o2] + I[c + o0].
    int32_t offs[8][4];
    for (int r = 1; r <= 7; ++r) {
      const int R = radius[r];
      offs[r][0] = -R * st - R;
      offs[r][1] = -R * st + R + 1;
      offs[r][2] = (R + 1) * st - R;
      offs[r][3] = (R + 1) * st + R + 1;
    }
    // Pass 2: box sums against integer thresholds T_k = floor(th_k * A_k)
    // (S1 - S2 <= th * A  <=>  S1 - S2 <= floor(th * A) for integer sums),
    // cached per set of scaled radii (ORB keypoints have a few sizes only).
    const uint8_t* rk = prepared.r.data();
    const int32_t* T = cache->Get(radius, prepared);
    for (int byte = 0; byte < bytes; ++byte) {
      unsigned value = 0;
      for (int bit = 0; bit < 8; ++bit) {
        const int k = byte * 8 + bit;
        const int32_t* o = offs[rk[k]];
        const uint32_t* p1 = I + C1[k];
        const uint32_t* p2 = I + C2[k];
        const uint32_t s1 = p1[o[3]] - p1[o[1]] - p1[o[2]] + p1[o[0]];
        const uint32_t s2 = p2[o[3]] - p2[o[1]] - p2[o[2]] + p2[o[0]];
        value |= static_cast<unsigned>(static_cast<int32_t>(s1 - s2) <= T[k]) << (7 - bit);
      }
      out[byte] = static_cast<uint8_t>(value);
    }
    return;
  }
  for (int byte = 0; byte < bytes; ++byte) {
    unsigned value = 0;
    for (int bit = 0; bit < 8; ++bit, ++f) {
      const float u1 = static_cast<float>(f->x1), v1 = static_cast<float>(f->y1);
      const float u2 = static_cast<float>(f->x2), v2 = static_cast<float>(f->y2);
      const int R = radius[f->r];
      const int64_t s1 = integral.ClampedSquare(RoundCoord(frame.X(u1, v1)), RoundCoord(frame.Y(u1, v1)), R);
      const int64_t s2 = integral.ClampedSquare(RoundCoord(frame.X(u2, v2)), RoundCoord(frame.Y(u2, v2)), R);
      const double d = static_cast<double>(s1 - s2);
      value |= static_cast<unsigned>(d <= static_cast<double>(f->threshold) * area[f->r]) << (7 - bit);
    }
    out[byte] = static_cast<uint8_t>(value);
  }
}

constexpr int kMinPart = 64;       // keypoints per thread, at least
constexpr int kMinBandRows = 16;   // image rows per thread, at least
constexpr int kStealChunk = 32;    // keypoints

// Chunks [0, count) of one thread's part, taken from the front by its owner
// and from the back by the others; -1 when none are left.
class ChunkRange {
 public:
  void Reset(int count) { state_.store(static_cast<uint64_t>(static_cast<uint32_t>(count)), std::memory_order_relaxed); }
  int TakeFront() { return Take(true); }
  int TakeBack() { return Take(false); }

 private:
  int Take(bool front) {
    uint64_t s = state_.load(std::memory_order_relaxed);
    for (;;) {
      const uint32_t lo = static_cast<uint32_t>(s >> 32), hi = static_cast<uint32_t>(s);  // [lo, hi) left
      if (lo >= hi) return -1;
      const uint64_t next = front ? (static_cast<uint64_t>(lo + 1) << 32) | hi
                                  : (static_cast<uint64_t>(lo) << 32) | (hi - 1);
      if (state_.compare_exchange_weak(s, next, std::memory_order_relaxed)) {
        return static_cast<int>(front ? lo : hi - 1);
      }
    }
  }
  std::atomic<uint64_t> state_{0};
};

// The pixel row of y, clamped to [0, rows - 1] (non-finite: 0).
int RowOf(float y, int rows) {
  return !(y > 0.0f) ? 0 : (y >= static_cast<float>(rows - 1) ? rows - 1 : static_cast<int>(y));
}

// Keypoint indices ordered by pixel row (non-finite or outside rows go to
// the nearest end), ties in index order: a counting sort, O(n + rows).
std::vector<int> RowOrder(const std::vector<cv::KeyPoint>& keypoints, int rows) {
  const int n = static_cast<int>(keypoints.size());
  std::vector<int> row(static_cast<size_t>(n));
  std::vector<int> count(static_cast<size_t>(rows) + 1, 0);
  for (int i = 0; i < n; ++i) {
    const int r = RowOf(keypoints[static_cast<size_t>(i)].pt.y, rows);
    row[static_cast<size_t>(i)] = r;
    ++count[static_cast<size_t>(r) + 1];
  }
  for (int r = 0; r < rows; ++r) count[static_cast<size_t>(r) + 1] += count[static_cast<size_t>(r)];
  std::vector<int> order(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<size_t>(count[static_cast<size_t>(row[static_cast<size_t>(i)])]++)] = i;
  return order;
}

}  // namespace

void ComputeBoxDescriptors(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                           const BoxTable& table, double patch_scale, int threads,
                           cv::Mat* descriptors) {
  LOWVIS_CHECK_ARG(descriptors != nullptr, "descriptors", "a non-null pointer", "nullptr");
  CheckTable(table);
  LOWVIS_CHECK_ARG(std::isfinite(patch_scale) && patch_scale > 0, "patch_scale", "a positive number", patch_scale);
  const int n = static_cast<int>(keypoints.size());
  descriptors->create(n, table.bits / 8, CV_8U);
  if (n == 0) return;
  CheckGray8(gray, "image");
  LOWVIS_CHECK_ARG(!gray.empty(), "image", "a non-empty image for " + std::to_string(n) + " keypoints",
                   "an empty image");
  // Reused per thread: a fresh 1 MB buffer per call would cost page faults.
  // (A named reference: a thread_local used inside the worker lambda would
  // be the worker's own, empty, instance.)
  thread_local internal::Integral tls_integral;
  internal::Integral& integral = tls_integral;
  const PreparedTable prepared(table);
  // Keypoints top to bottom (a counting sort by pixel row; ties in index
  // order), so that neighbouring ones share cached integral rows; each
  // descriptor row is still written to its keypoint's index.
  const std::vector<int> order = RowOrder(keypoints, gray.rows);
  auto describe = [&](int k0, int k1, ThresholdCache* cache) {
    for (int k = k0; k < k1; ++k) {
      const int i = order[static_cast<size_t>(k)];
      DescribeKeypoint(integral, keypoints[static_cast<size_t>(i)], table, prepared, patch_scale, cache,
                       descriptors->ptr<uint8_t>(i));
    }
  };
  const int t = std::min({ResolveThreads(threads), (n + kMinPart - 1) / kMinPart,
                          gray.rows / kMinBandRows});
  if (t <= 1) {
    integral.Compute(gray);
    ThresholdCache cache;
    describe(0, n, &cache);
    return;
  }
  // Thread b takes the b-th t-th of the keypoints in row order and writes
  // the band of integral rows they lie in, so that it mostly reads rows it
  // wrote itself: reading rows another core has just written costs a cache
  // transfer per line, which made the second thread up to 40 % slower per
  // keypoint. Each band starts from the integral row above it, built from
  // the column sums of the bands above (sums modulo 2^32: bit for bit the
  // serial integral). Three joins: column sums, bands, keypoints.
  ParallelPrewake(t);
  integral.Prepare(gray);
  std::vector<int> first(static_cast<size_t>(t) + 1), bound(static_cast<size_t>(t) + 1);
  for (int b = 0; b <= t; ++b) first[static_cast<size_t>(b)] = static_cast<int>(static_cast<int64_t>(n) * b / t);
  bound[0] = 0;
  bound[static_cast<size_t>(t)] = gray.rows;
  for (int b = 1; b < t; ++b) {
    const cv::KeyPoint& kp = keypoints[static_cast<size_t>(order[static_cast<size_t>(first[static_cast<size_t>(b)])])];
    bound[static_cast<size_t>(b)] = std::max(bound[static_cast<size_t>(b) - 1], RowOf(kp.pt.y, gray.rows));
  }
  const auto w = static_cast<size_t>(gray.cols);
  const auto stride = static_cast<size_t>(integral.stride);
  std::vector<uint32_t> sums(static_cast<size_t>(t) * w);
  ParallelFor(0, t, t, [&](int part) {  // column blocks; the last band's sums are never needed
    const int x0 = gray.cols * part / t, x1 = gray.cols * (part + 1) / t;
    for (int b = 0; b + 1 < t; ++b) {
      internal::Integral::ColumnSums(gray, bound[static_cast<size_t>(b)], bound[static_cast<size_t>(b) + 1], x0, x1,
                                     sums.data() + static_cast<size_t>(b) * w);
    }
  });
  // tops[b] = the final integral row above band b (tops[0] = zeros).
  std::vector<uint32_t> tops(static_cast<size_t>(t) * stride, 0u);
  for (int b = 1; b < t; ++b) {
    uint32_t* acc = sums.data() + static_cast<size_t>(b - 1) * w;  // running sums above band b
    if (b > 1) {
      const uint32_t* prev = sums.data() + static_cast<size_t>(b - 2) * w;
      for (size_t x = 0; x < w; ++x) acc[x] += prev[x];
    }
    internal::Integral::TopRow(acc, gray.cols, tops.data() + static_cast<size_t>(b) * stride);
  }
  ParallelFor(0, t, t, [&](int b) {
    integral.IntegrateRows(gray, bound[static_cast<size_t>(b)], bound[static_cast<size_t>(b) + 1],
                           tops.data() + static_cast<size_t>(b) * stride);
  });
  // The cost per keypoint varies (border keypoints take the clamped path),
  // so equal counts do not make equal work: a thread that has finished its
  // own part takes chunks from the far end of the others'.
  std::vector<ChunkRange> ranges(static_cast<size_t>(t));
  for (int b = 0; b < t; ++b) {
    const int count = first[static_cast<size_t>(b) + 1] - first[static_cast<size_t>(b)];
    ranges[static_cast<size_t>(b)].Reset((count + kStealChunk - 1) / kStealChunk);
  }
  ParallelFor(0, t, t, [&](int b) {
    ThresholdCache cache;
    for (int p = 0; p < t; ++p) {
      const int part = (b + p) % t;
      const int k_begin = first[static_cast<size_t>(part)], k_end = first[static_cast<size_t>(part) + 1];
      for (int c; (c = p == 0 ? ranges[static_cast<size_t>(part)].TakeFront()
                              : ranges[static_cast<size_t>(part)].TakeBack()) >= 0;) {
        const int k0 = k_begin + c * kStealChunk;
        describe(k0, std::min(k_end, k0 + kStealChunk), &cache);
      }
    }
  });
}

void ComputeBoxDescriptorsFromPatches(const cv::Mat& patches, const BoxTable& table,
                                      cv::Mat* descriptors) {
  LOWVIS_CHECK_ARG(descriptors != nullptr, "descriptors", "a non-null pointer", "nullptr");
  CheckTable(table);
  LOWVIS_CHECK_ARG(patches.type() == CV_8UC1 && patches.cols == kLearnedPatchSize &&
                       patches.rows % kLearnedPatchSize == 0,
                   "patches", "CV_8UC1 with 32 columns and 32*N rows",
                   TypeName(patches.type()) + " " + std::to_string(patches.cols) + "x" +
                       std::to_string(patches.rows));
  const int n = patches.rows / kLearnedPatchSize;
  descriptors->create(n, table.bits / 8, CV_8U);
  internal::Integral integral;
  const int bytes = table.bits / 8;
  for (int i = 0; i < n; ++i) {
    integral.Compute(patches.rowRange(i * kLearnedPatchSize, (i + 1) * kLearnedPatchSize));
    uint8_t* out = descriptors->ptr<uint8_t>(i);
    const BoxFeature* f = table.features.data();
    for (int byte = 0; byte < bytes; ++byte) {
      unsigned value = 0;
      for (int bit = 0; bit < 8; ++bit, ++f) {
        const int R = f->r;
        const uint32_t s1 = integral.Rect(f->x1 - R, f->y1 - R, f->x1 + R, f->y1 + R);
        const uint32_t s2 = integral.Rect(f->x2 - R, f->y2 - R, f->x2 + R, f->y2 + R);
        const double side = 2.0 * R + 1.0;
        const double d = static_cast<double>(static_cast<int64_t>(s1) - static_cast<int64_t>(s2));
        value |= static_cast<unsigned>(d <= static_cast<double>(f->threshold) * side * side) << (7 - bit);
      }
      out[byte] = static_cast<uint8_t>(value);
    }
  }
}

double BoxResponse(const cv::Mat& patch, const BoxFeature& f) {
  LOWVIS_CHECK_ARG(patch.type() == CV_8UC1 && patch.cols == kLearnedPatchSize && patch.rows == kLearnedPatchSize,
                   "patch", "a 32x32 CV_8UC1 patch", TypeName(patch.type()));
  LOWVIS_CHECK_ARG(IsValidBoxFeature(f), "feature", "boxes inside the patch, r in 1..7", f.r);
  int64_t s1 = 0, s2 = 0;
  for (int dy = -f.r; dy <= f.r; ++dy) {
    for (int dx = -f.r; dx <= f.r; ++dx) {
      s1 += patch.at<uint8_t>(f.y1 + dy, f.x1 + dx);
      s2 += patch.at<uint8_t>(f.y2 + dy, f.x2 + dx);
    }
  }
  const double side = 2.0 * f.r + 1.0;
  return static_cast<double>(s1 - s2) / (side * side);
}

}  // namespace lowvis
