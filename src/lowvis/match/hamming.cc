#include "lowvis/match/hamming.h"

#include <algorithm>
#include <cstring>

#include "lowvis/core/cpu.h"
#include "lowvis/match/internal/hamming_kernels.h"

namespace lowvis {
namespace {

match_internal::GatherFn Gather() {
  static const match_internal::GatherFn fn = [] {
#ifdef LOWVIS_MATCH_X86_KERNELS
    if (GetCpuFeatures().popcnt) return match_internal::GatherPopcnt;
#endif
    return match_internal::GatherScalar;
  }();
  return fn;
}

}  // namespace

void PackHammingRows(const cv::Mat& rows, std::vector<uint64_t>* out) {
  if (rows.empty()) return;
  const int words = HammingWords(rows.cols);
  const size_t base = out->size();
  out->resize(base + static_cast<size_t>(rows.rows) * words, 0);
  for (int r = 0; r < rows.rows; ++r) {
    const uchar* src = rows.ptr<uchar>(r);
    uint64_t* dst = out->data() + base + static_cast<size_t>(r) * words;
    for (int w = 0; w < words; ++w) {
      uint64_t v = 0;
      std::memcpy(&v, src + 8 * w, static_cast<size_t>(std::min(8, rows.cols - 8 * w)));
      dst[w] = v;
    }
  }
}

void HammingGather(const uint64_t* rows, int words, const uint32_t* ids, int n, const uint64_t* query,
                   uint32_t* dist) {
  Gather()(rows, words, ids, n, query, dist);
}

void HammingRange(const uint64_t* rows, int words, uint32_t first, int n, const uint64_t* query, uint32_t* dist) {
  uint32_t ids[64];
  while (n > 0) {
    const int m = std::min(n, 64);
    for (int i = 0; i < m; ++i) ids[i] = first + static_cast<uint32_t>(i);
    Gather()(rows, words, ids, m, query, dist);
    first += static_cast<uint32_t>(m);
    dist += m;
    n -= m;
  }
}

}  // namespace lowvis
