// Hamming distances for other layers (vocabulary trees, the global feature
// repository), dispatched at run time to the POPCNT kernel when the CPU has
// it (the portable kernel otherwise). Descriptors are rows of 64-bit words,
// little-endian, zero-padded at the end (PackHammingRows writes them).
// Reentrant.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// 64-bit words per descriptor of `bytes` bytes.
inline int HammingWords(int bytes) { return (bytes + 7) / 8; }

// Appends the rows of a CV_8UC1 matrix to `out` as HammingWords(cols) words each.
void PackHammingRows(const cv::Mat& rows, std::vector<uint64_t>* out);

// dist[i] = Hamming distance between `query` and rows[ids[i] * words ...], i < n.
void HammingGather(const uint64_t* rows, int words, const uint32_t* ids, int n, const uint64_t* query,
                   uint32_t* dist);

// The bit-sampling LSH key of a packed row: bit i of the key is bit
// positions[i] of the row (at most 32 positions).
inline uint32_t SampledBitsKey(const uint64_t* row, const std::vector<int>& positions) {
  uint32_t key = 0;
  for (size_t i = 0; i < positions.size(); ++i) {
    const int p = positions[i];
    key |= static_cast<uint32_t>((row[p >> 6] >> (p & 63)) & 1u) << i;
  }
  return key;
}

// dist[i] = Hamming distance between `query` and rows[(first + i) * words ...], i < n.
void HammingRange(const uint64_t* rows, int words, uint32_t first, int n, const uint64_t* query, uint32_t* dist);

}  // namespace lowvis
