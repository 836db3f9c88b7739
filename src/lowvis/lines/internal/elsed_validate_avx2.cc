// AVX2 path of ValidateOrientation (compiled with -mavx2, called only when the
// CPU has AVX2). Every value is formed by the same IEEE double operations, in
// the same order, as in the scalar path (GradientAt in elsed_kernels.h); -mavx2 does not
// enable FMA, so nothing is contracted.
#include <immintrin.h>

#include <cstring>

#include "lowvis/lines/internal/elsed_validate.h"

namespace lowvis::internal {

int ValidateOrientationAvx2(const int16_t* dx,
                            const int16_t* dy,
                            int w,
                            int h,
                            const int32_t* x,
                            const int32_t* y,
                            int n,
                            const ValidationLine& line,
                            double* abs_dot) {
  const __m256d cx = _mm256_set1_pd(line.cx), cy = _mm256_set1_pd(line.cy);
  const __m256d nx = _mm256_set1_pd(line.nx), ny = _mm256_set1_pd(line.ny);
  const __m256d tol = _mm256_set1_pd(line.tan_tolerance);
  const __m256d zero = _mm256_setzero_pd();
  const __m256d xmax = _mm256_set1_pd(w - 1), ymax = _mm256_set1_pd(h - 1);
  const __m256d sign = _mm256_set1_pd(-0.0);
  const __m128i w2 = _mm_set1_epi32(w - 2), h2 = _mm_set1_epi32(h - 2), wv = _mm_set1_epi32(w);
  // The 32 bits at plane + i hold plane[i] (low half) and plane[i + 1]. Four
  // scalar loads: faster than vpgatherdd on the AMD cores measured.
  auto pair = [](const int16_t* plane, const int32_t* i, int offset) {
    int32_t v[4];
    for (int k = 0; k < 4; ++k) std::memcpy(&v[k], plane + i[k] + offset, sizeof(int32_t));
    return _mm_set_epi32(v[3], v[2], v[1], v[0]);
  };
  auto bilinear = [&](const int16_t* plane, const int32_t* idx, __m256d fx, __m256d fy) {
    const __m128i t = pair(plane, idx, 0), b = pair(plane, idx, w);
    const __m128i t0 = _mm_srai_epi32(_mm_slli_epi32(t, 16), 16), t1 = _mm_srai_epi32(t, 16);
    const __m128i b0 = _mm_srai_epi32(_mm_slli_epi32(b, 16), 16), b1 = _mm_srai_epi32(b, 16);
    // plane[i] + fx * (plane[i + 1] - plane[i]), the difference in integers.
    const __m256d top =
        _mm256_add_pd(_mm256_cvtepi32_pd(t0), _mm256_mul_pd(fx, _mm256_cvtepi32_pd(_mm_sub_epi32(t1, t0))));
    const __m256d bottom =
        _mm256_add_pd(_mm256_cvtepi32_pd(b0), _mm256_mul_pd(fx, _mm256_cvtepi32_pd(_mm_sub_epi32(b1, b0))));
    return _mm256_add_pd(top, _mm256_mul_pd(fy, _mm256_sub_pd(bottom, top)));
  };
  int inliers = 0;
  for (int k = 0; k + 4 <= n; k += 4) {
    const __m256d px = _mm256_cvtepi32_pd(_mm_loadu_si128(reinterpret_cast<const __m128i*>(x + k)));
    const __m256d py = _mm256_cvtepi32_pd(_mm_loadu_si128(reinterpret_cast<const __m128i*>(y + k)));
    // d = nx (x - cx) + ny (y - cy); q = p - d n, clamped to the image (max and
    // min differ from std::clamp only in the sign of a zero, which no later
    // value depends on).
    const __m256d d =
        _mm256_add_pd(_mm256_mul_pd(nx, _mm256_sub_pd(px, cx)), _mm256_mul_pd(ny, _mm256_sub_pd(py, cy)));
    const __m256d qx = _mm256_min_pd(_mm256_max_pd(_mm256_sub_pd(px, _mm256_mul_pd(d, nx)), zero), xmax);
    const __m256d qy = _mm256_min_pd(_mm256_max_pd(_mm256_sub_pd(py, _mm256_mul_pd(d, ny)), zero), ymax);
    const __m128i x0 = _mm_min_epi32(_mm256_cvttpd_epi32(qx), w2);
    const __m128i y0 = _mm_min_epi32(_mm256_cvttpd_epi32(qy), h2);
    const __m256d fx = _mm256_sub_pd(qx, _mm256_cvtepi32_pd(x0));
    const __m256d fy = _mm256_sub_pd(qy, _mm256_cvtepi32_pd(y0));
    alignas(16) int32_t idx[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(idx), _mm_add_epi32(_mm_mullo_epi32(y0, wv), x0));
    const __m256d gx = bilinear(dx, idx, fx, fy);
    const __m256d gy = bilinear(dy, idx, fx, fy);
    const __m256d dot = _mm256_add_pd(_mm256_mul_pd(gx, nx), _mm256_mul_pd(gy, ny));
    const __m256d cross = _mm256_sub_pd(_mm256_mul_pd(gx, ny), _mm256_mul_pd(gy, nx));
    const __m256d adot = _mm256_andnot_pd(sign, dot);
    _mm256_storeu_pd(abs_dot + k, adot);
    const __m256d nonzero =
        _mm256_or_pd(_mm256_cmp_pd(gx, zero, _CMP_NEQ_UQ), _mm256_cmp_pd(gy, zero, _CMP_NEQ_UQ));
    const __m256d within = _mm256_cmp_pd(_mm256_andnot_pd(sign, cross), _mm256_mul_pd(tol, adot), _CMP_LE_OQ);
    inliers += __builtin_popcount(static_cast<unsigned>(_mm256_movemask_pd(_mm256_and_pd(nonzero, within))));
  }
  return inliers;
}

}  // namespace lowvis::internal
