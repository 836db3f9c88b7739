#include "lowvis/features/learned/hashsift.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/features/learned/patch_geometry.h"

namespace lowvis {
namespace internal {

void NormalizeSift(float* h) {
  float ss = 0;
  for (int i = 0; i < 128; ++i) ss += h[i] * h[i];
  float inv = ss > 0 ? 1.0f / std::sqrt(ss) : 0.0f;
  ss = 0;
  for (int i = 0; i < 128; ++i) {
    h[i] = std::min(h[i] * inv, 0.2f);
    ss += h[i] * h[i];
  }
  inv = ss > 0 ? 512.0f / std::sqrt(ss) : 0.0f;
  for (int i = 0; i < 128; ++i) h[i] = std::min(h[i] * inv, 255.0f);
}

}  // namespace internal

namespace {

constexpr int kP = kLearnedPatchSize;

// Per-coordinate tables of step 4 (same for x and y).
struct SiftTables {
  int cell0[kP];     // floor of the cell coordinate (-1..3)
  float frac[kP];    // its fractional part
  float gauss[kP];   // 1D Gaussian weight exp(-(c - 15.5)^2 / (2 * 16^2))
  SiftTables() {
    for (int c = 0; c < kP; ++c) {
      const float b = (static_cast<float>(c) - 3.5f) / 8.0f;
      const float f = std::floor(b);
      cell0[c] = static_cast<int>(f);
      frac[c] = b - f;
      const float d = static_cast<float>(c) - 15.5f;
      gauss[c] = std::exp(-d * d / (2.0f * 16.0f * 16.0f));
    }
  }
};

const SiftTables& Tables() {
  static const SiftTables t;
  return t;
}

// Gaussian blur of step 2 (cv::GaussianBlur, replicated border), any depth.
cv::Mat BlurImage(const cv::Mat& img, float sigma) {
  if (!(sigma > 0)) return img;
  cv::Mat out;
  cv::GaussianBlur(img, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return out;
}

void Histogram(const float* p, float* histogram) {
  const SiftTables& t = Tables();
  // Cells -1..4 padded to 0..5 so that no bounds test is needed.
  float hist[6 * 6 * 8];
  std::memset(hist, 0, sizeof(hist));
  constexpr float kBinsPerRad = 8.0f / 6.28318530718f;
  float mag[kP], ori[kP];
  for (int y = 1; y < kP - 1; ++y) {
    const int cy = t.cell0[y] + 1;
    const float fy = t.frac[y];
    const float* row = p + y * kP;
    const float* up = p + (y - 1) * kP;
    const float* down = p + (y + 1) * kP;
    // Magnitude and orientation (in bins) of the row: SSE2 over x = 0..31
    // (x = 0 and 31 read the neighbouring rows and are not used), the same
    // IEEE operations as internal::FastAtan2.
#if defined(__SSE2__)
    for (int x = 0; x < kP; x += 4) {
      const __m128 gx = _mm_sub_ps(_mm_loadu_ps(row + x + 1), _mm_loadu_ps(row + x - 1));
      const __m128 gy = _mm_sub_ps(_mm_loadu_ps(up + x), _mm_loadu_ps(down + x));
      _mm_storeu_ps(mag + x, _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(gx, gx), _mm_mul_ps(gy, gy))));
      const __m128 sign = _mm_set1_ps(-0.0f);
      const __m128 ax = _mm_andnot_ps(sign, gx), ay = _mm_andnot_ps(sign, gy);
      const __m128 mx = _mm_max_ps(ax, ay), mn = _mm_min_ps(ax, ay);
      const __m128 a = _mm_div_ps(mn, _mm_add_ps(mx, _mm_set1_ps(1e-30f)));
      const __m128 q = _mm_mul_ps(a, a);
      __m128 r = _mm_add_ps(_mm_set1_ps(-0.0851330f), _mm_mul_ps(q, _mm_set1_ps(0.0208351f)));
      r = _mm_add_ps(_mm_set1_ps(0.1801410f), _mm_mul_ps(q, r));
      r = _mm_add_ps(_mm_set1_ps(-0.3302995f), _mm_mul_ps(q, r));
      r = _mm_add_ps(_mm_set1_ps(0.9998660f), _mm_mul_ps(q, r));
      r = _mm_mul_ps(a, r);
      auto select = [](__m128 m, __m128 yes, __m128 no) { return _mm_or_ps(_mm_and_ps(m, yes), _mm_andnot_ps(m, no)); };
      r = select(_mm_cmpgt_ps(ay, ax), _mm_sub_ps(_mm_set1_ps(1.57079632679f), r), r);
      r = select(_mm_cmplt_ps(gx, _mm_setzero_ps()), _mm_sub_ps(_mm_set1_ps(3.14159265359f), r), r);
      r = select(_mm_cmplt_ps(gy, _mm_setzero_ps()), _mm_sub_ps(_mm_set1_ps(6.28318530718f), r), r);
      _mm_storeu_ps(ori + x, _mm_mul_ps(r, _mm_set1_ps(kBinsPerRad)));
    }
#else
    for (int x = 1; x < kP - 1; ++x) {
      const float gx = row[x + 1] - row[x - 1];
      const float gy = up[x] - down[x];
      mag[x] = std::sqrt(gx * gx + gy * gy);
      ori[x] = internal::FastAtan2(gy, gx) * kBinsPerRad;
    }
#endif
    for (int x = 1; x < kP - 1; ++x) {
      const float o = ori[x];
      int o0 = static_cast<int>(o);
      const float fo = o - static_cast<float>(o0);
      o0 &= 7;
      const int o1 = (o0 + 1) & 7;
      const float w = mag[x] * t.gauss[x] * t.gauss[y];
      const int cx = t.cell0[x] + 1;
      const float fx = t.frac[x];
      const float wy[2] = {w * (1.0f - fy), w * fy};
      const float wx[2] = {1.0f - fx, fx};
      for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
          const float v = wy[j] * wx[i];
          float* h = hist + ((cy + j) * 6 + (cx + i)) * 8;
          h[o0] += v * (1.0f - fo);
          h[o1] += v * fo;
        }
      }
    }
  }
  for (int cy = 0; cy < 4; ++cy) {
    for (int cx = 0; cx < 4; ++cx) {
      std::memcpy(histogram + (cy * 4 + cx) * 8, hist + ((cy + 1) * 6 + (cx + 1)) * 8, sizeof(float) * 8);
    }
  }
  internal::NormalizeSift(histogram);
}

// Pyramid of cv::pyrDown levels, built up to the level the keypoints need,
// each level optionally blurred (step 2 done once per level).
struct Pyramid {
  std::vector<cv::Mat> levels;
  void Build(const cv::Mat& gray, int max_level, float sigma) {
    std::vector<cv::Mat> raw(1, gray);
    for (int l = 1; l <= max_level; ++l) {
      const cv::Mat& prev = raw.back();
      if (prev.cols < 8 || prev.rows < 8) break;
      cv::Mat next;
      cv::pyrDown(prev, next);
      raw.push_back(next);
    }
    levels.clear();
    for (const cv::Mat& m : raw) levels.push_back(BlurImage(m, sigma));
  }
};

int LevelFor(float s) { return s <= 1.0f ? 0 : std::max(0, static_cast<int>(std::floor(std::log2(s) + 0.5f))); }

inline float Lerp(const uint8_t* r0, const uint8_t* r1, int x0, int x1, float fx, float fy) {
  const float top = static_cast<float>(r0[x0]) + fx * (static_cast<float>(r0[x1]) - static_cast<float>(r0[x0]));
  const float bottom = static_cast<float>(r1[x0]) + fx * (static_cast<float>(r1[x1]) - static_cast<float>(r1[x0]));
  return top + fy * (bottom - top);
}

float SampleBilinear(const cv::Mat& img, float x, float y) {
  x = std::min(std::max(x, 0.0f), static_cast<float>(img.cols - 1));
  y = std::min(std::max(y, 0.0f), static_cast<float>(img.rows - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  return Lerp(img.ptr<uint8_t>(y0), img.ptr<uint8_t>(y1), x0, x1, x - static_cast<float>(x0), y - static_cast<float>(y0));
}

// Step 1: bilinear samples of the frame points, replicated border. When the
// whole patch maps inside [0, W-1) x [0, H-1) no clamping is needed and the
// arithmetic is the same as SampleBilinear's.
void Rectify(const Pyramid& pyramid, const cv::KeyPoint& kp, double patch_scale, float* out) {
  const PatchFrame frame = MakePatchFrame(kp, patch_scale);
  const int level = std::min(LevelFor(frame.s), static_cast<int>(pyramid.levels.size()) - 1);
  const cv::Mat& img = pyramid.levels[static_cast<size_t>(level)];
  const float inv = 1.0f / static_cast<float>(1 << level);
  const float ext = (std::fabs(frame.a) + std::fabs(frame.b)) * 15.5f + 1.0f;
  const bool inside = (frame.cx - ext) * inv >= 0 && (frame.cy - ext) * inv >= 0 &&
                      (frame.cx + ext) * inv < static_cast<float>(img.cols - 1) &&
                      (frame.cy + ext) * inv < static_cast<float>(img.rows - 1);
  const size_t step = img.step[0];
  const uint8_t* base = img.ptr<uint8_t>(0);
  for (int v = 0; v < kP; ++v) {
    for (int u = 0; u < kP; ++u) {
      const float fu = static_cast<float>(u), fv = static_cast<float>(v);
      const float x = frame.X(fu, fv) * inv, y = frame.Y(fu, fv) * inv;
      if (inside) {
        const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
        const uint8_t* r0 = base + static_cast<size_t>(y0) * step;
        out[v * kP + u] = Lerp(r0, r0 + step, x0, x0 + 1, x - static_cast<float>(x0), y - static_cast<float>(y0));
      } else {
        out[v * kP + u] = SampleBilinear(img, x, y);
      }
    }
  }
}

int MaxLevel(const std::vector<cv::KeyPoint>& keypoints, double patch_scale) {
  int level = 0;
  for (const cv::KeyPoint& kp : keypoints) level = std::max(level, LevelFor(MakePatchFrame(kp, patch_scale).s));
  return std::min(level, 10);
}

void CheckPatches(const cv::Mat& patches, bool allow_float) {
  const bool type_ok = patches.type() == CV_8UC1 || (allow_float && patches.type() == CV_32FC1);
  LOWVIS_CHECK_ARG(type_ok && patches.cols == kP && patches.rows % kP == 0, "patches",
                   std::string(allow_float ? "CV_8UC1 or CV_32FC1" : "CV_8UC1") + " with 32 columns and 32*N rows",
                   TypeName(patches.type()) + " " + std::to_string(patches.cols) + "x" + std::to_string(patches.rows));
}

void CheckTable(const HashSiftTable& table) {
  LOWVIS_CHECK_ARG(table.bits == 256 || table.bits == 512, "table.bits", "256 or 512", table.bits);
  LOWVIS_CHECK_ARG(table.weights.size() == static_cast<size_t>(table.bits) * 129, "table.weights",
                   std::to_string(table.bits * 129) + " values", table.weights.size());
}

}  // namespace

void RectifyPatches(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                    double patch_scale, bool as_uint8, int threads, cv::Mat* patches) {
  LOWVIS_CHECK_ARG(patches != nullptr, "patches", "a non-null pointer", "nullptr");
  const int n = static_cast<int>(keypoints.size());
  patches->create(n * kP, kP, as_uint8 ? CV_8UC1 : CV_32FC1);
  if (n == 0) return;
  CheckGray8(gray, "image");
  LOWVIS_CHECK_ARG(!gray.empty(), "image", "a non-empty image for keypoints", "an empty image");
  Pyramid pyramid;
  pyramid.Build(gray, MaxLevel(keypoints, patch_scale), 0.0f);
  ParallelFor(0, n, threads, [&](int i) {
    float buf[kP * kP];
    Rectify(pyramid, keypoints[static_cast<size_t>(i)], patch_scale, buf);
    if (as_uint8) {
      uint8_t* out = patches->ptr<uint8_t>(i * kP);
      for (int k = 0; k < kP * kP; ++k) out[k] = cv::saturate_cast<uint8_t>(buf[k]);
    } else {
      std::memcpy(patches->ptr<float>(i * kP), buf, sizeof(buf));
    }
  });
}

void SiftPatchHistogram(const float* patch, float sigma, float* histogram) {
  const cv::Mat p(kP, kP, CV_32F, const_cast<float*>(patch));
  const cv::Mat blurred = BlurImage(p, sigma);
  Histogram(blurred.isContinuous() ? blurred.ptr<float>() : blurred.clone().ptr<float>(), histogram);
}

void ComputeSiftHistogramsFromPatches(const cv::Mat& patches, float sigma, int threads,
                                      cv::Mat* histograms) {
  LOWVIS_CHECK_ARG(histograms != nullptr, "histograms", "a non-null pointer", "nullptr");
  CheckPatches(patches, true);
  const int n = patches.rows / kP;
  histograms->create(n, 128, CV_32F);
  ParallelFor(0, n, threads, [&](int i) {
    // Blur in the patch's own depth (as keypoint mode blurs the 8-bit image).
    const cv::Mat blurred = BlurImage(patches.rowRange(i * kP, (i + 1) * kP), sigma);
    float buf[kP * kP];
    for (int y = 0; y < kP; ++y) {
      if (blurred.type() == CV_8UC1) {
        const uint8_t* row = blurred.ptr<uint8_t>(y);
        for (int x = 0; x < kP; ++x) buf[y * kP + x] = row[x];
      } else {
        std::memcpy(buf + y * kP, blurred.ptr<float>(y), sizeof(float) * kP);
      }
    }
    Histogram(buf, histograms->ptr<float>(i));
  });
}

void ProjectHashSift(const cv::Mat& histograms, const HashSiftTable& table, int threads,
                     cv::Mat* descriptors) {
  LOWVIS_CHECK_ARG(descriptors != nullptr, "descriptors", "a non-null pointer", "nullptr");
  CheckTable(table);
  LOWVIS_CHECK_ARG(histograms.type() == CV_32FC1 && histograms.cols == 128, "histograms",
                   "CV_32FC1 with 128 columns", TypeName(histograms.type()));
  const int n = histograms.rows, bits = table.bits;
  // Transposed weights: wt[j * bits + k] = W[k][j], so that each output
  // accumulates over j in ascending order (vectorised across k).
  std::vector<float> wt(static_cast<size_t>(129) * bits);
  for (int k = 0; k < bits; ++k) {
    for (int j = 0; j < 129; ++j) wt[static_cast<size_t>(j) * bits + k] = table.weights[static_cast<size_t>(k) * 129 + j];
  }
  descriptors->create(n, bits / 8, CV_8U);
  constexpr int kChunk = 32;
  const int chunks = (n + kChunk - 1) / kChunk;
  ParallelFor(0, chunks, std::min(ResolveThreads(threads), std::max(chunks, 1)), [&](int c) {
    // Four histograms at a time share each weight row; every output still
    // accumulates over j in ascending order.
    std::vector<float> y(static_cast<size_t>(4 * bits));
    const int end = std::min(n, (c + 1) * kChunk);
    for (int i0 = c * kChunk; i0 < end; i0 += 4) {
      const int m = std::min(4, end - i0);
      const float* h[4];
      for (int q = 0; q < 4; ++q) h[q] = histograms.ptr<float>(i0 + std::min(q, m - 1));
      float* y0 = y.data();
      float* y1 = y0 + bits;
      float* y2 = y1 + bits;
      float* y3 = y2 + bits;
      for (int k = 0; k < bits; ++k) y0[k] = y1[k] = y2[k] = y3[k] = wt[static_cast<size_t>(k)];
      for (int j = 0; j < 128; ++j) {
        const float h0 = h[0][j], h1 = h[1][j], h2 = h[2][j], h3 = h[3][j];
        const float* __restrict w = wt.data() + static_cast<size_t>(j + 1) * bits;
        float* __restrict a0 = y0;
        float* __restrict a1 = y1;
        float* __restrict a2 = y2;
        float* __restrict a3 = y3;
        for (int k = 0; k < bits; ++k) {
          a0[k] += w[k] * h0;
          a1[k] += w[k] * h1;
          a2[k] += w[k] * h2;
          a3[k] += w[k] * h3;
        }
      }
      for (int q = 0; q < m; ++q) {
        const float* yy = y.data() + static_cast<size_t>(q) * bits;
        uint8_t* out = descriptors->ptr<uint8_t>(i0 + q);
        for (int b = 0; b < bits / 8; ++b) {
          unsigned v = 0;
          for (int t = 0; t < 8; ++t) v |= static_cast<unsigned>(yy[b * 8 + t] > 0.0f) << (7 - t);
          out[b] = static_cast<uint8_t>(v);
        }
      }
    }
  });
}

void ComputeHashSift(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                     const HashSiftTable& table, double patch_scale, int threads,
                     cv::Mat* descriptors) {
  LOWVIS_CHECK_ARG(descriptors != nullptr, "descriptors", "a non-null pointer", "nullptr");
  CheckTable(table);
  LOWVIS_CHECK_ARG(std::isfinite(patch_scale) && patch_scale > 0, "patch_scale", "a positive number", patch_scale);
  const int n = static_cast<int>(keypoints.size());
  if (n == 0) {
    descriptors->create(0, table.bits / 8, CV_8U);
    return;
  }
  CheckGray8(gray, "image");
  LOWVIS_CHECK_ARG(!gray.empty(), "image", "a non-empty image for keypoints", "an empty image");
  Pyramid pyramid;
  pyramid.Build(gray, MaxLevel(keypoints, patch_scale), table.sigma);
  cv::Mat histograms(n, 128, CV_32F);
  constexpr int kChunk = 16;
  const int chunks = (n + kChunk - 1) / kChunk;
  ParallelFor(0, chunks, std::min(ResolveThreads(threads), chunks), [&](int c) {
    float buf[kP * kP];
    const int end = std::min(n, (c + 1) * kChunk);
    for (int i = c * kChunk; i < end; ++i) {
      Rectify(pyramid, keypoints[static_cast<size_t>(i)], patch_scale, buf);
      Histogram(buf, histograms.ptr<float>(i));
    }
  });
  ProjectHashSift(histograms, table, threads, descriptors);
}

void ComputeHashSiftFromPatches(const cv::Mat& patches, const HashSiftTable& table,
                                cv::Mat* descriptors) {
  CheckTable(table);
  CheckPatches(patches, false);
  cv::Mat histograms;
  ComputeSiftHistogramsFromPatches(patches, table.sigma, 1, &histograms);
  ProjectHashSift(histograms, table, 1, descriptors);
}

}  // namespace lowvis
