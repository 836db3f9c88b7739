// Brute-force descriptor matching: Hamming (binary descriptors, SIMD kernels
// chosen at run time) and L2 (float descriptors), kNN with the ratio test, a
// mutual check and a radius. See lsh.h for an approximate index for large
// binary sets.
//
// Tie rule. Neighbours are ordered by (distance, train index), ascending:
// among train rows at the same distance the one with the smaller index comes
// first, and a row is only displaced by a strictly closer one. This is the
// order cv::BFMatcher::knnMatch produces, so results are identical to it for
// Hamming. For L2 the key is the squared distance as computed in float
// (then reported as its square root).
//
// Inputs. Descriptors are one per row: CV_8UC1 for cv::NORM_HAMMING (any
// number of bytes per row, up to kMaxHammingBytes; 32 and 64 bytes have
// specialised kernels), CV_32FC1 for cv::NORM_L2 (up to kMaxL2Columns).
// Matrices must be 2-D and continuous (a row range of a continuous matrix
// is; a column range is not: clone() it). An empty query or train gives an
// empty result. Violations throw std::invalid_argument("ARG: expected X, got Y").
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// Limits of the brute-force matchers (larger inputs throw std::invalid_argument).
inline constexpr int kMaxDescriptorRows = 1 << 26;  // rows of query and of train
inline constexpr int kMaxHammingBytes = 4096;       // bytes per binary descriptor
inline constexpr int kMaxL2Columns = 1 << 16;       // floats per float descriptor

// Filters of Match().
struct MatchOptions {
  float ratio = 0.f;        // Lowe ratio test: keep best if best < ratio * second (0 = off;
                            // in (0, 1]); a query with a single train row passes
  bool mutual = false;      // keep only mutual nearest neighbours (best of each other)
  float max_distance = -1;  // radius: drop matches with distance > max_distance (< 0 = off)
  int threads = 1;          // 0 = all hardware threads
};

// The k nearest train rows of every query row, ascending by (distance, train
// index) (see the tie rule above). norm: cv::NORM_HAMMING or cv::NORM_L2.
// k >= 1; threads >= 0 (0 = all hardware threads); results do not depend on
// the thread count or the kernel. On return out->size() == query.rows and
// (*out)[i] holds min(k, train.rows) cv::DMatch(i, trainIdx, imgIdx = 0, distance),
// imgIdx 0 as cv::BFMatcher gives for a single train matrix.
// NORM_HAMMING uses DefaultHammingKernel().
void KnnMatch(const cv::Mat& query, const cv::Mat& train, int norm, int k, int threads,
              std::vector<std::vector<cv::DMatch>>* out);

// Nearest-neighbour matches after the ratio, mutual and radius filters of
// `options` (k = 2 search when the ratio test is on), at most one per query,
// sorted by queryIdx. With `mutual` the result is one-to-one.
std::vector<cv::DMatch> Match(const cv::Mat& query, const cv::Mat& train, int norm,
                              const MatchOptions& options);

// The Hamming kernels. kAuto = DefaultHammingKernel().
enum class HammingKernel {
  kAuto,
  kScalar,  // portable C++ (__builtin_popcountll), no ISA flags: the fallback everywhere
  kPopcnt,  // the scalar code compiled with -mpopcnt (x86)
  kAvx2,    // AVX2, nibble-LUT popcount (vpshufb + vpsadbw), 4 train rows per block
  kAvx512,  // AVX-512F/BW + VPOPCNTDQ, 8 train rows per zmm block, 8 queries per pass
};

// "auto", "scalar", "popcnt", "avx2" or "avx512".
const char* HammingKernelName(HammingKernel kernel);

// The kernel with that name ("auto" allowed); std::invalid_argument otherwise.
HammingKernel ParseHammingKernel(const std::string& name);

// The kernels the running CPU supports, slowest first (kScalar is always there).
std::vector<HammingKernel> AvailableHammingKernels();

// The kernel KnnMatch uses: $LOWVIS_FORCE_KERNEL (scalar|popcnt|avx2|avx512)
// when set and non-empty, else the last of AvailableHammingKernels(). Read
// once per process. Throws std::invalid_argument naming LOWVIS_FORCE_KERNEL
// when it names an unknown kernel or one this CPU lacks.
HammingKernel DefaultHammingKernel();

// KnnMatch for cv::NORM_HAMMING with an explicit kernel (kAuto = default);
// std::invalid_argument if the kernel is not available on this CPU.
void KnnMatchHamming(const cv::Mat& query, const cv::Mat& train, int k, int threads,
                     HammingKernel kernel, std::vector<std::vector<cv::DMatch>>* out);

}  // namespace lowvis
