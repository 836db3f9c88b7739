// AVX-512F + VPOPCNTDQ Hamming kernels (compiled with -mavx512f -mavx512bw
// -mavx512vpopcntdq; called only when the CPU has them).
//
// Layout: blocks of 8 train rows, word w of the 8 rows in one zmm (see
// PackedTrain). For a block, the W train words are loaded once into
// registers and shared by kQ queries (8 for 256 bits, 4 for 512 bits, where
// more would spill): per query and word one vpxorq with a
// broadcast of the query word, one vpopcntq and one vpaddq give the 8
// distances of the block. The key (distance << 32 | index) is formed in the
// register and the per-lane best/second keys are updated with
// vpminuq/vpmaxuq/vpminuq, so the tie rule (smaller index first) costs
// nothing. The 8 lanes' top-2 are merged at the end of the train scan.
#if defined(__x86_64__) || defined(__i386__)
#if defined(__GNUC__) && !defined(__clang__)
// GCC 12 reports the _mm512_undefined_epi32() pass-through of unmasked
// AVX-512 intrinsics as maybe-uninitialized (a known false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <cstdint>

#include "lowvis/match/internal/hamming_kernels.h"

namespace lowvis::match_internal {
namespace {

inline void Merge8(const __m512i b1, const __m512i b2, uint64_t* out) {
  alignas(64) uint64_t k[16];
  _mm512_store_si512(reinterpret_cast<__m512i*>(k), b1);
  _mm512_store_si512(reinterpret_cast<__m512i*>(k + 8), b2);
  uint64_t m1 = kNoKey, m2 = kNoKey;
  for (int i = 0; i < 16; ++i) {
    const uint64_t key = k[i];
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

// Index vector of the last block: lanes past `rows` get all ones, so their
// key is kNoKey whatever the distance.
inline __m512i TailIndex(__m512i idx, int valid) {
  const __mmask8 invalid = static_cast<__mmask8>(~((1u << valid) - 1u));
  return _mm512_mask_mov_epi64(idx, invalid, _mm512_set1_epi64(-1));
}

// kWords > 0: words known at compile time, train block kept in registers.
template <int kWords, int kQ>
void Top2Group(const PackedTrain& train, const uint64_t* q, uint64_t* out) {
  const int words = train.words;
  const int blocks = (train.rows + 7) / 8;
  const int last_valid = train.rows - (blocks - 1) * 8;
  __m512i b1[kQ], b2[kQ];
  for (int i = 0; i < kQ; ++i) b1[i] = b2[i] = _mm512_set1_epi64(-1);
  __m512i idx = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
  const __m512i eight = _mm512_set1_epi64(8);
  const uint64_t* tb = train.data;
  for (int b = 0; b < blocks; ++b, tb += static_cast<int64_t>(words) * 8) {
    if (b == blocks - 1 && last_valid < 8) idx = TailIndex(idx, last_valid);
    if constexpr (kWords > 0) {
      __m512i t[kWords];
      for (int w = 0; w < kWords; ++w) t[w] = _mm512_load_si512(tb + 8 * w);
      for (int i = 0; i < kQ; ++i) {
        const uint64_t* qi = q + i * kWords;
        __m512i acc = _mm512_popcnt_epi64(
            _mm512_xor_si512(t[0], _mm512_set1_epi64(static_cast<long long>(qi[0]))));
        for (int w = 1; w < kWords; ++w) {
          acc = _mm512_add_epi64(acc, _mm512_popcnt_epi64(_mm512_xor_si512(
                                          t[w], _mm512_set1_epi64(static_cast<long long>(qi[w])))));
        }
        const __m512i key = _mm512_or_si512(_mm512_slli_epi64(acc, 32), idx);
        const __m512i hi = _mm512_max_epu64(b1[i], key);
        b1[i] = _mm512_min_epu64(b1[i], key);
        b2[i] = _mm512_min_epu64(b2[i], hi);
      }
    } else {
      for (int i = 0; i < kQ; ++i) {
        const uint64_t* qi = q + static_cast<int64_t>(i) * words;
        __m512i acc = _mm512_setzero_si512();
        for (int w = 0; w < words; ++w) {
          acc = _mm512_add_epi64(
              acc, _mm512_popcnt_epi64(_mm512_xor_si512(
                       _mm512_load_si512(tb + 8 * w), _mm512_set1_epi64(static_cast<long long>(qi[w])))));
        }
        const __m512i key = _mm512_or_si512(_mm512_slli_epi64(acc, 32), idx);
        const __m512i hi = _mm512_max_epu64(b1[i], key);
        b1[i] = _mm512_min_epu64(b1[i], key);
        b2[i] = _mm512_min_epu64(b2[i], hi);
      }
    }
    idx = _mm512_add_epi64(idx, eight);
  }
  for (int i = 0; i < kQ; ++i) Merge8(b1[i], b2[i], out + 2 * i);
}

template <int kWords, int kQ>
void Top2All(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out) {
  const int words = train.words;
  for (int q0 = 0; q0 < nq; q0 += kQ) {
    Top2Group<kWords, kQ>(train, queries + static_cast<int64_t>(q0) * words, out + 2 * q0);
  }
}

}  // namespace

void Top2Avx512(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out) {
  if (train.rows == 0) {
    for (int i = 0; i < 2 * nq; ++i) out[i] = kNoKey;
    return;
  }
  if (train.words == 4) {
    Top2All<4, 8>(train, queries, nq, out);
  } else if (train.words == 8) {
    Top2All<8, 4>(train, queries, nq, out);
  } else {
    Top2All<0, 4>(train, queries, nq, out);
  }
}

void DistancesAvx512(const PackedTrain& train, const uint64_t* query, uint32_t* dist) {
  const int words = train.words;
  const int blocks = (train.rows + 7) / 8;
  const uint64_t* tb = train.data;
  for (int b = 0; b < blocks; ++b, tb += static_cast<int64_t>(words) * 8) {
    __m512i acc = _mm512_setzero_si512();
    for (int w = 0; w < words; ++w) {
      acc = _mm512_add_epi64(
          acc, _mm512_popcnt_epi64(_mm512_xor_si512(
                   _mm512_load_si512(tb + 8 * w), _mm512_set1_epi64(static_cast<long long>(query[w])))));
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dist + 8 * b), _mm512_cvtepi64_epi32(acc));
  }
}

}  // namespace lowvis::match_internal
#endif
