// AVX2 Hamming kernels (compiled with -mavx2 -mpopcnt; called only when the
// CPU has AVX2).
//
// Layout: blocks of 4 train rows, word w of the 4 rows in one ymm (see
// PackedTrain). Popcount by the nibble lookup of Mula et al.: vpshufb on the
// low and high nibbles gives per-byte counts, which are summed as bytes over
// up to 31 words (31 * 8 <= 255) and then reduced to the 4 per-row distances
// with one vpsadbw. Keys (distance << 32 | index) are compared as signed
// 64-bit integers (every key is < 2^63; "no candidate" is INT64_MAX here and
// kNoKey on output), so the tie rule is the same as in every kernel.
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>

#include <cstdint>

#include "lowvis/match/internal/hamming_kernels.h"

namespace lowvis::match_internal {
namespace {

constexpr long long kNone = 0x7fffffffffffffffLL;

struct Lut {
  __m256i table;
  __m256i low_mask;
};

inline Lut MakeLut() {
  return {_mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3,
                           1, 2, 2, 3, 2, 3, 3, 4),
          _mm256_set1_epi8(0x0f)};
}

inline __m256i ByteCounts(__m256i x, const Lut& lut) {
  const __m256i lo = _mm256_and_si256(x, lut.low_mask);
  const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(x, 4), lut.low_mask);
  return _mm256_add_epi8(_mm256_shuffle_epi8(lut.table, lo), _mm256_shuffle_epi8(lut.table, hi));
}

// The 4 distances of query q to the block at tb (words words).
template <int kWords>
inline __m256i BlockDistances(const uint64_t* tb, const uint64_t* q, int words, const Lut& lut) {
  const int n = kWords > 0 ? kWords : words;
  __m256i total = _mm256_setzero_si256();
  for (int w0 = 0; w0 < n; w0 += 31) {
    const int w1 = (n - w0 < 31) ? n : w0 + 31;
    __m256i bytes = _mm256_setzero_si256();
    for (int w = w0; w < w1; ++w) {
      const __m256i x = _mm256_xor_si256(
          _mm256_load_si256(reinterpret_cast<const __m256i*>(tb + 4 * w)),
          _mm256_set1_epi64x(static_cast<long long>(q[w])));
      bytes = _mm256_add_epi8(bytes, ByteCounts(x, lut));
    }
    total = _mm256_add_epi64(total, _mm256_sad_epu8(bytes, _mm256_setzero_si256()));
  }
  return total;
}

inline void Merge4(__m256i b1, __m256i b2, uint64_t* out) {
  alignas(32) uint64_t k[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(k), b1);
  _mm256_store_si256(reinterpret_cast<__m256i*>(k + 4), b2);
  uint64_t m1 = kNoKey, m2 = kNoKey;
  for (int i = 0; i < 8; ++i) {
    const uint64_t key = k[i] == static_cast<uint64_t>(kNone) ? kNoKey : k[i];
    if (key < m2) {
      if (key < m1) {
        m2 = m1;
        m1 = key;
      } else {
        m2 = key;
      }
    }
  }
  out[0] = m1;
  out[1] = m2;
}

template <int kWords, int kQ>
void Top2Group(const PackedTrain& train, const uint64_t* q, uint64_t* out, const Lut& lut) {
  const int words = kWords > 0 ? kWords : train.words;
  const int blocks = (train.rows + 3) / 4;
  const int last_valid = train.rows - (blocks - 1) * 4;
  __m256i b1[kQ], b2[kQ];
  for (int i = 0; i < kQ; ++i) b1[i] = b2[i] = _mm256_set1_epi64x(kNone);
  __m256i idx = _mm256_setr_epi64x(0, 1, 2, 3);
  const __m256i four = _mm256_set1_epi64x(4);
  const uint64_t* tb = train.data;
  for (int b = 0; b < blocks; ++b, tb += static_cast<int64_t>(words) * 4) {
    if (b == blocks - 1 && last_valid < 4) {
      // Lanes past the last row: key = INT64_MAX whatever the distance.
      const __m256i lane = _mm256_setr_epi64x(0, 1, 2, 3);
      const __m256i invalid = _mm256_cmpgt_epi64(lane, _mm256_set1_epi64x(last_valid - 1));
      idx = _mm256_blendv_epi8(idx, _mm256_set1_epi64x(kNone), invalid);
    }
    for (int i = 0; i < kQ; ++i) {
      const __m256i d = BlockDistances<kWords>(tb, q + static_cast<int64_t>(i) * words, words, lut);
      const __m256i key = _mm256_or_si256(_mm256_slli_epi64(d, 32), idx);
      const __m256i gt = _mm256_cmpgt_epi64(b1[i], key);  // key is the new best
      const __m256i hi = _mm256_blendv_epi8(key, b1[i], gt);
      b1[i] = _mm256_blendv_epi8(b1[i], key, gt);
      b2[i] = _mm256_blendv_epi8(b2[i], hi, _mm256_cmpgt_epi64(b2[i], hi));
    }
    idx = _mm256_add_epi64(idx, four);
  }
  for (int i = 0; i < kQ; ++i) Merge4(b1[i], b2[i], out + 2 * i);
}

template <int kWords>
void Top2All(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out) {
  constexpr int kQ = 4;
  const Lut lut = MakeLut();
  const int words = train.words;
  for (int q0 = 0; q0 < nq; q0 += kQ) {
    Top2Group<kWords, kQ>(train, queries + static_cast<int64_t>(q0) * words, out + 2 * q0, lut);
  }
}

}  // namespace

void Top2Avx2(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out) {
  if (train.rows == 0) {
    for (int i = 0; i < 2 * nq; ++i) out[i] = kNoKey;
    return;
  }
  if (train.words == 4) {
    Top2All<4>(train, queries, nq, out);
  } else if (train.words == 8) {
    Top2All<8>(train, queries, nq, out);
  } else {
    Top2All<0>(train, queries, nq, out);
  }
}

void DistancesAvx2(const PackedTrain& train, const uint64_t* query, uint32_t* dist) {
  const Lut lut = MakeLut();
  const int words = train.words;
  const int blocks = (train.rows + 3) / 4;
  const uint64_t* tb = train.data;
  alignas(32) uint64_t d[4];
  for (int b = 0; b < blocks; ++b, tb += static_cast<int64_t>(words) * 4) {
    _mm256_store_si256(reinterpret_cast<__m256i*>(d), BlockDistances<0>(tb, query, words, lut));
    for (int j = 0; j < 4; ++j) dist[4 * b + j] = static_cast<uint32_t>(d[j]);
  }
}

}  // namespace lowvis::match_internal
#endif
