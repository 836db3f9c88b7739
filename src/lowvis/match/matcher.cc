#include "lowvis/match/matcher.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>

#include "lowvis/core/cpu.h"
#include "lowvis/core/error.h"
#include "lowvis/core/parallel.h"
#include "lowvis/match/internal/descriptors.h"
#include "lowvis/match/internal/hamming_kernels.h"

namespace lowvis {
namespace {

using match_internal::AlignedWords;
using match_internal::kNoKey;
using match_internal::PackedTrain;

struct KernelEntry {
  HammingKernel kernel;
  int lanes;
  match_internal::Top2Fn top2;
  match_internal::DistancesFn distances;
  bool (*available)();
};

bool Always() { return true; }
#ifdef LOWVIS_MATCH_X86_KERNELS
bool HasPopcnt() { return GetCpuFeatures().popcnt; }
bool HasAvx2() { return GetCpuFeatures().avx2 && GetCpuFeatures().popcnt; }
bool HasAvx512() {
  const CpuFeatures& f = GetCpuFeatures();
  return f.avx512f && f.avx512bw && f.avx512vpopcntdq && f.popcnt;
}
#endif

// Slowest first. A NEON kernel would add a row here.
const KernelEntry kKernels[] = {
    {HammingKernel::kScalar, 1, match_internal::Top2Scalar, match_internal::DistancesScalar, Always},
#ifdef LOWVIS_MATCH_X86_KERNELS
    {HammingKernel::kPopcnt, 1, match_internal::Top2Popcnt, match_internal::DistancesPopcnt,
     HasPopcnt},
    {HammingKernel::kAvx2, 4, match_internal::Top2Avx2, match_internal::DistancesAvx2, HasAvx2},
    {HammingKernel::kAvx512, 8, match_internal::Top2Avx512, match_internal::DistancesAvx512,
     HasAvx512},
#endif
};

const KernelEntry* FindKernel(HammingKernel kernel) {
  for (const KernelEntry& e : kKernels) {
    if (e.kernel == kernel) return &e;
  }
  return nullptr;
}

bool IsAvailable(HammingKernel kernel) {
  const KernelEntry* e = FindKernel(kernel);
  return e != nullptr && e->available();
}

std::string AvailableNames() {
  std::string s;
  for (const HammingKernel k : AvailableHammingKernels()) {
    if (!s.empty()) s += "|";
    s += HammingKernelName(k);
  }
  return s;
}

HammingKernel ResolveDefault() {
  const char* env = std::getenv("LOWVIS_FORCE_KERNEL");
  if (env != nullptr && env[0] != '\0') {
    HammingKernel k = HammingKernel::kAuto;
    try {
      k = ParseHammingKernel(env);
    } catch (const std::invalid_argument&) {
      ThrowBadArgument("LOWVIS_FORCE_KERNEL", "one of " + AvailableNames(), std::string(env));
    }
    if (k == HammingKernel::kAuto) return AvailableHammingKernels().back();
    LOWVIS_CHECK_ARG(IsAvailable(k), "LOWVIS_FORCE_KERNEL",
                     "a kernel this CPU supports (" + AvailableNames() + ")", std::string(env));
    return k;
  }
  return AvailableHammingKernels().back();
}

void CheckCommon(int k, int threads, const void* out) {
  LOWVIS_CHECK_ARG(k >= 1, "k", ">= 1", k);
  LOWVIS_CHECK_ARG(threads >= 0, "threads", ">= 0 (0 = all hardware threads)", threads);
  LOWVIS_CHECK_ARG(out != nullptr, "out", "a non-null pointer", "nullptr");
}

// Sets out to query_rows empty vectors (reusing their storage); true if there
// is nothing more to do.
bool PrepareOutput(int query_rows, int train_rows, std::vector<std::vector<cv::DMatch>>* out) {
  out->resize(static_cast<size_t>(query_rows));
  for (auto& v : *out) v.clear();
  return query_rows == 0 || train_rows == 0;
}

// Query chunking for threads: guided scheduling. Chunks are taken in order
// by whichever thread is free; each is about 1/(2 t) of the rows still left,
// in multiples of 8, never under kMinChunk rows. The large first chunks keep
// the per-chunk cost low, and the small last ones let the threads finish
// within a few microseconds of each other (equal chunks of 1/16 of the work
// left one thread idle for half a chunk on average, 5 % of a 2-thread call).
// Returns the chunk starts followed by the end (nq8).
std::vector<int> GuidedChunks(int nq8, int threads) {
  constexpr int kMinChunk = 16;
  std::vector<int> starts;
  if (threads <= 1) return {0, nq8};
  for (int q = 0; q < nq8;) {
    starts.push_back(q);
    const int left = nq8 - q;
    int size = (left / (2 * threads) + 7) / 8 * 8;
    size = std::min(left, std::max(kMinChunk, size));
    q += size;
  }
  starts.push_back(nq8);
  return starts;
}

inline cv::DMatch KeyToMatch(int query_idx, uint64_t key) {
  return cv::DMatch(query_idx, static_cast<int>(key & 0xffffffffu), 0, static_cast<float>(key >> 32));
}

void KnnHamming(const cv::Mat& query, const cv::Mat& train, int k, int threads,
                const KernelEntry& kernel, std::vector<std::vector<cv::DMatch>>* out) {
  const int nq = query.rows;
  const int t = std::max(1, std::min(ResolveThreads(threads), (nq + 7) / 8));
  ParallelPrewake(t);
  const int words = match_internal::WordsFor(train.cols);
  PackedTrain pt;
  pt.rows = train.rows;
  pt.words = words;
  pt.lanes = kernel.lanes;
  const int nq8 = (nq + 7) / 8 * 8;
  const std::vector<int> starts = GuidedChunks(nq8, t);
  const int chunks = static_cast<int>(starts.size()) - 1;
  const int keep = std::min(k, train.rows);
  if (k <= 2) {
    // With threads and a train set that fits a core's cache, every thread
    // packs its own copy when it takes its first chunk: reading a copy the
    // caller has just written pulls every line from the caller's cache (about
    // 10 % of a 2-thread call at 256 bits), while packing from the source rows
    // costs 5 us per 2000 rows. A larger set is read from memory either way,
    // so it is packed once and shared.
    constexpr size_t kOwnCopyMaxBytes = size_t{1} << 20;
    const bool own_copies =
        t > 1 && static_cast<size_t>(train.rows) * static_cast<size_t>(words) * 8 <= kOwnCopyMaxBytes;
    std::vector<AlignedWords> copies(own_copies ? static_cast<size_t>(t) : 1);
    if (!own_copies) copies[0] = match_internal::PackRows(train, kernel.lanes, train.rows);
    std::atomic<int> next_copy{0};
    static std::atomic<uint64_t> calls{0};
    const uint64_t call = ++calls;
    ParallelFor(0, chunks, t, [&](int c) {
      thread_local uint64_t copy_call = 0;
      thread_local int copy_slot = 0;
      if (own_copies && copy_call != call) {
        copy_call = call;
        copy_slot = next_copy.fetch_add(1);
        copies[static_cast<size_t>(copy_slot)] = match_internal::PackRows(train, kernel.lanes, train.rows);
      }
      PackedTrain mine = pt;
      mine.data = copies[own_copies ? static_cast<size_t>(copy_slot) : 0].data();
      const int q0 = starts[static_cast<size_t>(c)];
      const int q1 = starts[static_cast<size_t>(c) + 1];
      // Each chunk packs its own queries (zero rows up to a multiple of 8).
      const AlignedWords queries =
          match_internal::PackRows(query.rowRange(q0, std::min(q1, nq)), 1, q1 - q0);
      std::vector<uint64_t> keys(static_cast<size_t>(2 * (q1 - q0)));
      kernel.top2(mine, queries.data(), q1 - q0, keys.data());
      for (int q = q0; q < std::min(q1, nq); ++q) {
        std::vector<cv::DMatch>& m = (*out)[static_cast<size_t>(q)];
        m.reserve(static_cast<size_t>(keep));
        for (int j = 0; j < keep; ++j) m.push_back(KeyToMatch(q, keys[static_cast<size_t>(2 * (q - q0) + j)]));
      }
    });
    return;
  }
  const AlignedWords packed = match_internal::PackRows(train, kernel.lanes, train.rows);
  pt.data = packed.data();
  const int padded_rows = (train.rows + kernel.lanes - 1) / kernel.lanes * kernel.lanes;
  ParallelFor(0, chunks, t, [&](int c) {
    const int q0 = starts[static_cast<size_t>(c)];
    const int q1 = std::min(nq, starts[static_cast<size_t>(c) + 1]);
    if (q0 >= q1) return;
    const AlignedWords queries = match_internal::PackRows(query.rowRange(q0, q1), 1, q1 - q0);
    std::vector<uint32_t> dist(static_cast<size_t>(padded_rows));
    std::vector<uint64_t> keys(static_cast<size_t>(train.rows));
    for (int q = q0; q < q1; ++q) {
      kernel.distances(pt, queries.data() + static_cast<int64_t>(q - q0) * words, dist.data());
      for (int r = 0; r < train.rows; ++r) {
        keys[static_cast<size_t>(r)] = (static_cast<uint64_t>(dist[static_cast<size_t>(r)]) << 32) |
                                       static_cast<uint64_t>(r);
      }
      std::partial_sort(keys.begin(), keys.begin() + keep, keys.end());
      std::vector<cv::DMatch>& m = (*out)[static_cast<size_t>(q)];
      m.reserve(static_cast<size_t>(keep));
      for (int j = 0; j < keep; ++j) m.push_back(KeyToMatch(q, keys[static_cast<size_t>(j)]));
    }
  });
}

// Squared L2 distance in float with 8 partial sums in a fixed order.
float SquaredL2(const float* a, const float* b, int n) {
  float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) {
      const float d = a[i + j] - b[i + j];
      acc[j] += d * d;
    }
  }
  for (int j = 0; i < n; ++i, ++j) {
    const float d = a[i] - b[i];
    acc[j] += d * d;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

void KnnL2(const cv::Mat& query, const cv::Mat& train, int k, int threads,
           std::vector<std::vector<cv::DMatch>>* out) {
  const int nq = query.rows;
  const int n = train.rows;
  const int dims = train.cols;
  const int keep = std::min(k, n);
  const int t = std::max(1, std::min(ResolveThreads(threads), nq));
  const int chunk = std::max(1, (nq + 4 * t - 1) / (4 * t));
  const int chunks = (nq + chunk - 1) / chunk;
  ParallelFor(0, chunks, t, [&](int c) {
    std::vector<uint64_t> keys(static_cast<size_t>(n));
    for (int q = c * chunk; q < std::min(nq, (c + 1) * chunk); ++q) {
      const float* a = query.ptr<float>(q);
      for (int r = 0; r < n; ++r) {
        const float d2 = SquaredL2(a, train.ptr<float>(r), dims);
        uint32_t bits = 0;
        std::memcpy(&bits, &d2, sizeof(bits));
        keys[static_cast<size_t>(r)] = (static_cast<uint64_t>(bits) << 32) | static_cast<uint64_t>(r);
      }
      std::partial_sort(keys.begin(), keys.begin() + keep, keys.end());
      std::vector<cv::DMatch>& m = (*out)[static_cast<size_t>(q)];
      m.reserve(static_cast<size_t>(keep));
      for (int j = 0; j < keep; ++j) {
        const uint64_t key = keys[static_cast<size_t>(j)];
        const uint32_t bits = static_cast<uint32_t>(key >> 32);
        float d2 = 0;
        std::memcpy(&d2, &bits, sizeof(d2));
        m.emplace_back(q, static_cast<int>(key & 0xffffffffu), 0, std::sqrt(d2));
      }
    }
  });
}

}  // namespace

const char* HammingKernelName(HammingKernel kernel) {
  switch (kernel) {
    case HammingKernel::kAuto: return "auto";
    case HammingKernel::kScalar: return "scalar";
    case HammingKernel::kPopcnt: return "popcnt";
    case HammingKernel::kAvx2: return "avx2";
    case HammingKernel::kAvx512: return "avx512";
  }
  return "unknown";
}

HammingKernel ParseHammingKernel(const std::string& name) {
  for (const HammingKernel k : {HammingKernel::kAuto, HammingKernel::kScalar, HammingKernel::kPopcnt,
                                HammingKernel::kAvx2, HammingKernel::kAvx512}) {
    if (name == HammingKernelName(k)) return k;
  }
  ThrowBadArgument("kernel", "auto, scalar, popcnt, avx2 or avx512", name);
}

std::vector<HammingKernel> AvailableHammingKernels() {
  std::vector<HammingKernel> v;
  for (const KernelEntry& e : kKernels) {
    if (e.available()) v.push_back(e.kernel);
  }
  return v;
}

HammingKernel DefaultHammingKernel() {
  static const HammingKernel kernel = ResolveDefault();
  return kernel;
}

void KnnMatchHamming(const cv::Mat& query, const cv::Mat& train, int k, int threads,
                     HammingKernel kernel, std::vector<std::vector<cv::DMatch>>* out) {
  CheckCommon(k, threads, out);
  match_internal::CheckPair(query, train, cv::NORM_HAMMING);
  if (kernel == HammingKernel::kAuto) kernel = DefaultHammingKernel();
  LOWVIS_CHECK_ARG(IsAvailable(kernel), "kernel",
                   "a kernel this CPU supports (" + AvailableNames() + ")", HammingKernelName(kernel));
  if (PrepareOutput(query.rows, train.rows, out)) return;
  KnnHamming(query, train, k, threads, *FindKernel(kernel), out);
}

void KnnMatch(const cv::Mat& query, const cv::Mat& train, int norm, int k, int threads,
              std::vector<std::vector<cv::DMatch>>* out) {
  CheckCommon(k, threads, out);
  match_internal::CheckPair(query, train, norm);
  if (norm == cv::NORM_HAMMING) {
    KnnMatchHamming(query, train, k, threads, HammingKernel::kAuto, out);
    return;
  }
  if (PrepareOutput(query.rows, train.rows, out)) return;
  KnnL2(query, train, k, threads, out);
}

std::vector<cv::DMatch> Match(const cv::Mat& query, const cv::Mat& train, int norm,
                              const MatchOptions& options) {
  LOWVIS_CHECK_ARG(options.ratio >= 0.f && options.ratio <= 1.f, "options.ratio",
                   "0 (off) or a value in (0, 1]", options.ratio);
  LOWVIS_CHECK_ARG(!std::isnan(options.max_distance), "options.max_distance",
                   "a number (< 0 = off)", options.max_distance);
  LOWVIS_CHECK_ARG(options.threads >= 0, "options.threads", ">= 0 (0 = all hardware threads)",
                   options.threads);
  const int k = options.ratio > 0.f ? 2 : 1;
  std::vector<std::vector<cv::DMatch>> knn;
  KnnMatch(query, train, norm, k, options.threads, &knn);
  std::vector<std::vector<cv::DMatch>> reverse;
  if (options.mutual) KnnMatch(train, query, norm, 1, options.threads, &reverse);
  std::vector<cv::DMatch> matches;
  for (size_t q = 0; q < knn.size(); ++q) {
    const std::vector<cv::DMatch>& nn = knn[q];
    if (nn.empty()) continue;
    const cv::DMatch& best = nn[0];
    if (options.ratio > 0.f && nn.size() >= 2 && !(best.distance < options.ratio * nn[1].distance)) {
      continue;
    }
    if (options.max_distance >= 0.f && best.distance > options.max_distance) continue;
    if (options.mutual) {
      const std::vector<cv::DMatch>& back = reverse[static_cast<size_t>(best.trainIdx)];
      if (back.empty() || back[0].trainIdx != static_cast<int>(q)) continue;
    }
    matches.push_back(best);
  }
  return matches;
}

}  // namespace lowvis
