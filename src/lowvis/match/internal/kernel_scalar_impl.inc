// The row-major (lanes = 1) Hamming kernels, included by kernel_scalar.cc
// (portable flags) and kernel_popcnt.cc (-mpopcnt) with LOWVIS_KERNEL_SUFFIX
// set to the name suffix. Everything here has internal linkage except the
// three suffixed functions. Structure: 4 queries share each train row load;
// the best and second-best keys stay in registers.
#include <cstdint>

#include "lowvis/match/internal/hamming_kernels.h"

#define LOWVIS_CAT2(a, b) a##b
#define LOWVIS_CAT(a, b) LOWVIS_CAT2(a, b)
#define LOWVIS_KFN(name) LOWVIS_CAT(name, LOWVIS_KERNEL_SUFFIX)

namespace lowvis::match_internal {
namespace {

inline uint64_t Popcount64(uint64_t x) { return static_cast<uint64_t>(__builtin_popcountll(x)); }

// Hamming distance of two rows of `words` words; kWords > 0 fixes it at compile time.
template <int kWords>
inline uint64_t RowDistance(const uint64_t* a, const uint64_t* b, int words) {
  const int n = kWords > 0 ? kWords : words;
  uint64_t d = 0;
  for (int w = 0; w < n; ++w) d += Popcount64(a[w] ^ b[w]);
  return d;
}

inline void Insert2(uint64_t key, uint64_t& b1, uint64_t& b2) {
  if (key < b2) {
    if (key < b1) {
      b2 = b1;
      b1 = key;
    } else {
      b2 = key;
    }
  }
}

template <int kWords>
void Top2Rows(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out) {
  const int words = kWords > 0 ? kWords : train.words;
  constexpr int kQ = 4;
  for (int q0 = 0; q0 < nq; q0 += kQ) {
    const uint64_t* q = queries + static_cast<int64_t>(q0) * words;
    uint64_t b1[kQ], b2[kQ];
    for (int i = 0; i < kQ; ++i) b1[i] = b2[i] = kNoKey;
    const uint64_t* t = train.data;
    for (int r = 0; r < train.rows; ++r, t += words) {
      for (int i = 0; i < kQ; ++i) {
        const uint64_t key = (RowDistance<kWords>(q + i * words, t, words) << 32) |
                             static_cast<uint64_t>(r);
        Insert2(key, b1[i], b2[i]);
      }
    }
    for (int i = 0; i < kQ; ++i) {
      out[2 * (q0 + i)] = b1[i];
      out[2 * (q0 + i) + 1] = b2[i];
    }
  }
}

}  // namespace

void LOWVIS_KFN(Top2)(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out) {
  if (train.words == 4) {
    Top2Rows<4>(train, queries, nq, out);
  } else if (train.words == 8) {
    Top2Rows<8>(train, queries, nq, out);
  } else {
    Top2Rows<0>(train, queries, nq, out);
  }
}

void LOWVIS_KFN(Distances)(const PackedTrain& train, const uint64_t* query, uint32_t* dist) {
  const int words = train.words;
  const uint64_t* t = train.data;
  for (int r = 0; r < train.rows; ++r, t += words) {
    dist[r] = static_cast<uint32_t>(RowDistance<0>(query, t, words));
  }
}

void LOWVIS_KFN(Gather)(const uint64_t* rows, int words, const uint32_t* ids, int n,
                        const uint64_t* query, uint32_t* dist) {
  for (int i = 0; i < n; ++i) {
    dist[i] = static_cast<uint32_t>(
        RowDistance<0>(query, rows + static_cast<int64_t>(ids[i]) * words, words));
  }
}

}  // namespace lowvis::match_internal

#undef LOWVIS_KFN
#undef LOWVIS_CAT
#undef LOWVIS_CAT2
