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

// dist[i] = Hamming distance between `query` and rows[(first + i) * words ...], i < n.
void HammingRange(const uint64_t* rows, int words, uint32_t first, int n, const uint64_t* query, uint32_t* dist);

}  // namespace lowvis
