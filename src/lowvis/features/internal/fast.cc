#include "lowvis/features/internal/fast.h"

#include <algorithm>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace lowvis::internal {
namespace {

// Circle of radius 3, clockwise from (0, -3).
constexpr int kCircleX[16] = {0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1};
constexpr int kCircleY[16] = {-3, -3, -2, -1, 0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3};

// True when the 16-bit circular mask has 9 consecutive set bits.
inline bool HasArc9(uint32_t m) {
  m |= m << 16;
  uint32_t r = m & (m >> 1);  // runs >= 2
  r &= r >> 2;                // >= 4
  r &= r >> 4;                // >= 8
  r &= m >> 8;                // >= 9
  return (r & 0xFFFFu) != 0;
}

// Full segment test of pixel p at threshold t; returns true for a corner.
inline bool SegmentTest(const uint8_t* p, const int offsets[16], int t) {
  const int v = p[0];
  const int hi = v + t, lo = v - t;
  uint32_t bright = 0, dark = 0;
  for (int k = 0; k < 16; ++k) {
    const int a = p[offsets[k]];
    bright |= static_cast<uint32_t>(a > hi) << k;
    dark |= static_cast<uint32_t>(a < lo) << k;
  }
  return HasArc9(bright) || HasArc9(dark);
}

// The score of one polarity: the largest 9-arc minimum of sign * (circle - v).
inline int ScoreOne(const uint8_t* p, const int offsets[16], bool bright) {
  const int v = p[0];
  alignas(16) int16_t e[32];
  for (int k = 0; k < 16; ++k) {
    const int diff = bright ? p[offsets[k]] - v : v - p[offsets[k]];
    e[k] = e[k + 16] = static_cast<int16_t>(diff);
  }
#if defined(__SSE2__)
  __m128i lo = _mm_load_si128(reinterpret_cast<const __m128i*>(e));
  __m128i hi = _mm_load_si128(reinterpret_cast<const __m128i*>(e + 8));
  for (int j = 1; j < 9; ++j) {
    lo = _mm_min_epi16(lo, _mm_loadu_si128(reinterpret_cast<const __m128i*>(e + j)));
    hi = _mm_min_epi16(hi, _mm_loadu_si128(reinterpret_cast<const __m128i*>(e + 8 + j)));
  }
  __m128i m = _mm_max_epi16(lo, hi);
  m = _mm_max_epi16(m, _mm_srli_si128(m, 8));
  m = _mm_max_epi16(m, _mm_srli_si128(m, 4));
  m = _mm_max_epi16(m, _mm_srli_si128(m, 2));
  return static_cast<int16_t>(_mm_cvtsi128_si32(m) & 0xFFFF);
#else
  int best = -255;
  for (int k = 0; k < 16; ++k) {
    int m = e[k];
    for (int j = 1; j < 9; ++j) m = std::min<int>(m, e[k + j]);
    best = std::max(best, m);
  }
  return best;
#endif
}

// Scalar pre-test on the pixels 1/5/9/13 (indices 0/4/8/12): a 9-arc covers
// two consecutive of them.
inline bool PreTest(const uint8_t* p, const int offsets[16], int t) {
  const int v = p[0];
  const int hi = v + t, lo = v - t;
  const int a0 = p[offsets[0]], a4 = p[offsets[4]], a8 = p[offsets[8]], a12 = p[offsets[12]];
  const bool b0 = a0 > hi, b4 = a4 > hi, b8 = a8 > hi, b12 = a12 > hi;
  const bool d0 = a0 < lo, d4 = a4 < lo, d8 = a8 < lo, d12 = a12 < lo;
  return (b0 && b4) || (b4 && b8) || (b8 && b12) || (b12 && b0) || (d0 && d4) || (d4 && d8) ||
         (d8 && d12) || (d12 && d0);
}

// Blocks with at least this many pre-test candidates take the SIMD exact test.
constexpr int kSimdFullTestMin = 2;

}  // namespace

void Fast9Offsets(size_t step, int offsets[16]) {
  for (int k = 0; k < 16; ++k) {
    offsets[k] = kCircleX[k] + kCircleY[k] * static_cast<int>(step);
  }
}

int Fast9Score(const uint8_t* p, const int offsets[16]) {
  // The minimum of each 9-arc of the doubled circle, bright (circle - centre)
  // and dark (centre - circle); the score is the largest of them.
  const int v = p[0];
  alignas(16) int16_t b[32], d[32];
  for (int k = 0; k < 16; ++k) {
    const int e = p[offsets[k]] - v;
    b[k] = b[k + 16] = static_cast<int16_t>(e);
    d[k] = d[k + 16] = static_cast<int16_t>(-e);
  }
#if defined(__SSE2__)
  __m128i blo = _mm_load_si128(reinterpret_cast<const __m128i*>(b));
  __m128i bhi = _mm_load_si128(reinterpret_cast<const __m128i*>(b + 8));
  __m128i dlo = _mm_load_si128(reinterpret_cast<const __m128i*>(d));
  __m128i dhi = _mm_load_si128(reinterpret_cast<const __m128i*>(d + 8));
  for (int j = 1; j < 9; ++j) {
    blo = _mm_min_epi16(blo, _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + j)));
    bhi = _mm_min_epi16(bhi, _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + 8 + j)));
    dlo = _mm_min_epi16(dlo, _mm_loadu_si128(reinterpret_cast<const __m128i*>(d + j)));
    dhi = _mm_min_epi16(dhi, _mm_loadu_si128(reinterpret_cast<const __m128i*>(d + 8 + j)));
  }
  __m128i m = _mm_max_epi16(_mm_max_epi16(blo, bhi), _mm_max_epi16(dlo, dhi));
  m = _mm_max_epi16(m, _mm_srli_si128(m, 8));
  m = _mm_max_epi16(m, _mm_srli_si128(m, 4));
  m = _mm_max_epi16(m, _mm_srli_si128(m, 2));
  const int best = static_cast<int16_t>(_mm_cvtsi128_si32(m) & 0xFFFF);
#else
  int best = -255;
  for (int k = 0; k < 16; ++k) {
    int bright = b[k], dark = d[k];
    for (int j = 1; j < 9; ++j) {
      bright = std::min<int>(bright, b[k + j]);
      dark = std::min<int>(dark, d[k + j]);
    }
    best = std::max(best, std::max(bright, dark));
  }
#endif
  // A corner at threshold t has every pixel of some 9-arc differing by more
  // than t: it is a corner for every t < best.
  return std::max(best, 0);
}

void DetectFast9(const cv::Mat& gray, cv::Rect rect, int threshold, cv::Mat* score_map,
                 std::vector<FastCorner>* corners) {
  rect &= cv::Rect(3, 3, std::max(0, gray.cols - 6), std::max(0, gray.rows - 6));
  if (rect.empty()) return;
  int offsets[16];
  Fast9Offsets(gray.step[0], offsets);
  const int t = threshold;
  const int x0 = rect.x, x1 = rect.x + rect.width;
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    const uint8_t* row = gray.ptr<uint8_t>(y);
    uint8_t* score_row = score_map->ptr<uint8_t>(y);
    int x = x0;
    auto full_test = [&](int px) {
      const uint8_t* p = row + px;
      if (SegmentTest(p, offsets, t)) {
        const int score = std::max(ScoreOne(p, offsets, true), ScoreOne(p, offsets, false));
        score_row[px] = static_cast<uint8_t>(std::min(score, 255));
        corners->push_back({px, y, score});
      }
    };
#if defined(__SSE2__)
    const uint8_t* up = gray.ptr<uint8_t>(y - 3);
    const uint8_t* down = gray.ptr<uint8_t>(y + 3);
    const std::ptrdiff_t step = static_cast<std::ptrdiff_t>(gray.step[0]);
    const __m128i tv = _mm_set1_epi8(static_cast<char>(t));
    const __m128i zero = _mm_setzero_si128();
    // Blocks of 16 pixels; the last one is moved back to end at x1 and skips
    // the lanes already done, so no scalar tail is left when width >= 16.
    for (; x < x1 && x1 - x0 >= 16; x += 16) {
      unsigned lanes = 0xFFFFu;
      if (x + 16 > x1) {
        lanes = (0xFFFFu << (x - (x1 - 16))) & 0xFFFFu;
        x = x1 - 16;
      }
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x));
      const __m128i hi = _mm_adds_epu8(v, tv);
      const __m128i lo = _mm_subs_epu8(v, tv);
      const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(up + x));
      const __m128i a4 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x + 3));
      const __m128i a8 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(down + x));
      const __m128i a12 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x - 3));
      // 0xFF where the circle pixel is NOT brighter than v + t (resp. darker than v - t).
      const __m128i nb0 = _mm_cmpeq_epi8(_mm_subs_epu8(a0, hi), zero);
      const __m128i nb4 = _mm_cmpeq_epi8(_mm_subs_epu8(a4, hi), zero);
      const __m128i nb8 = _mm_cmpeq_epi8(_mm_subs_epu8(a8, hi), zero);
      const __m128i nb12 = _mm_cmpeq_epi8(_mm_subs_epu8(a12, hi), zero);
      const __m128i nd0 = _mm_cmpeq_epi8(_mm_subs_epu8(lo, a0), zero);
      const __m128i nd4 = _mm_cmpeq_epi8(_mm_subs_epu8(lo, a4), zero);
      const __m128i nd8 = _mm_cmpeq_epi8(_mm_subs_epu8(lo, a8), zero);
      const __m128i nd12 = _mm_cmpeq_epi8(_mm_subs_epu8(lo, a12), zero);
      const __m128i no_bright =
          _mm_and_si128(_mm_and_si128(_mm_or_si128(nb0, nb4), _mm_or_si128(nb4, nb8)),
                        _mm_and_si128(_mm_or_si128(nb8, nb12), _mm_or_si128(nb12, nb0)));
      const __m128i no_dark =
          _mm_and_si128(_mm_and_si128(_mm_or_si128(nd0, nd4), _mm_or_si128(nd4, nd8)),
                        _mm_and_si128(_mm_or_si128(nd8, nd12), _mm_or_si128(nd12, nd0)));
      unsigned mask = ~static_cast<unsigned>(_mm_movemask_epi8(_mm_and_si128(no_bright, no_dark))) &
                      lanes;
      if (mask == 0) continue;
      {
        // Exact scores of all 16 pixels at once. With saturating differences e_k = max(0, a_k - v) (bright) and
        // max(0, v - a_k) (dark), the score is the largest minimum of e over
        // a 9-arc (minima of 2, 4, 8, then 9 consecutive positions); a pixel
        // is a corner iff its score > t. A pixel has no 9-arcs of both
        // polarities, so max(bright, dark) is its score.
        __m128i eb[16], ed[16];
        for (int k = 0; k < 16; ++k) {
          const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(
              row + x + kCircleX[k] + kCircleY[k] * step));
          eb[k] = _mm_subs_epu8(a, v);
          ed[k] = _mm_subs_epu8(v, a);
        }
        __m128i mb2[16], md2[16], mb4[16], md4[16];
        for (int k = 0; k < 16; ++k) {
          mb2[k] = _mm_min_epu8(eb[k], eb[(k + 1) & 15]);
          md2[k] = _mm_min_epu8(ed[k], ed[(k + 1) & 15]);
        }
        for (int k = 0; k < 16; ++k) {
          mb4[k] = _mm_min_epu8(mb2[k], mb2[(k + 2) & 15]);
          md4[k] = _mm_min_epu8(md2[k], md2[(k + 2) & 15]);
        }
        __m128i score = zero;
        for (int k = 0; k < 16; ++k) {
          const __m128i b9 = _mm_min_epu8(_mm_min_epu8(mb4[k], mb4[(k + 4) & 15]), eb[(k + 8) & 15]);
          const __m128i d9 = _mm_min_epu8(_mm_min_epu8(md4[k], md4[(k + 4) & 15]), ed[(k + 8) & 15]);
          score = _mm_max_epu8(score, _mm_max_epu8(b9, d9));
        }
        const __m128i is_corner = _mm_cmpeq_epi8(_mm_subs_epu8(score, tv), zero);  // 0xFF: no corner
        unsigned found = ~static_cast<unsigned>(_mm_movemask_epi8(is_corner)) & lanes;
        if (found == 0) continue;
        alignas(16) uint8_t scores[16];
        _mm_store_si128(reinterpret_cast<__m128i*>(scores), score);
        while (found != 0) {
          const int bit = __builtin_ctz(found);
          found &= found - 1;
          const int px = x + bit;
          score_row[px] = scores[bit];
          corners->push_back({px, y, scores[bit]});
        }
      }
    }
#endif
    for (; x < x1; ++x) {
      if (PreTest(row + x, offsets, t)) full_test(x);
    }
  }
}

size_t SuppressNonMax(const cv::Mat& score_map, std::vector<FastCorner>* corners, size_t begin,
                      size_t end) {
  size_t out = begin;
  for (size_t i = begin; i < end; ++i) {
    const FastCorner c = (*corners)[i];
    const uint8_t* above = score_map.ptr<uint8_t>(c.y - 1) + c.x;
    const uint8_t* here = score_map.ptr<uint8_t>(c.y) + c.x;
    const uint8_t* below = score_map.ptr<uint8_t>(c.y + 1) + c.x;
    const int s = here[0];
    const bool keep = s > above[-1] && s > above[0] && s > above[1] && s > here[-1] &&
                      s >= here[1] && s >= below[-1] && s >= below[0] && s >= below[1];
    if (keep) (*corners)[out++] = c;
  }
  return out;
}

}  // namespace lowvis::internal
