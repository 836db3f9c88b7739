#include "lowvis/match/lsh.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <numeric>
#include <string>

#include "lowvis/core/error.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/rng.h"
#include "lowvis/match/hamming.h"
#include "lowvis/match/internal/descriptors.h"
#include "lowvis/match/matcher.h"

namespace lowvis {

HammingLsh::HammingLsh(HammingLshOptions options) : options_(options) {}

uint32_t HammingLsh::Key(const uint64_t* row, int table) const {
  return SampledBitsKey(row, bits_[static_cast<size_t>(table)]);
}

void HammingLsh::Build(const cv::Mat& train) {
  const HammingLshOptions& o = options_;
  LOWVIS_CHECK_ARG(o.tables >= 1 && o.tables <= 64, "options.tables", "1..64", o.tables);
  LOWVIS_CHECK_ARG(o.key_bits >= 1 && o.key_bits <= 20, "options.key_bits", "1..20", o.key_bits);
  LOWVIS_CHECK_ARG(o.probe_radius >= 0 && o.probe_radius <= 2, "options.probe_radius", "0..2",
                   o.probe_radius);
  match_internal::CheckDescriptors(train, "train", cv::NORM_HAMMING);
  if (!train.empty()) {
    LOWVIS_CHECK_ARG(o.key_bits <= 8 * train.cols, "options.key_bits",
                     "<= the descriptor's " + std::to_string(8 * train.cols) + " bits", o.key_bits);
  }
  rows_ = train.empty() ? 0 : train.rows;
  bytes_ = train.empty() ? 0 : train.cols;
  words_ = match_internal::WordsFor(bytes_);
  data_.clear();
  PackHammingRows(train, &data_);
  bits_.assign(static_cast<size_t>(o.tables), {});
  offsets_.assign(static_cast<size_t>(o.tables), {});
  items_.assign(static_cast<size_t>(o.tables), {});
  if (rows_ == 0) return;
  Rng rng(o.seed);
  std::vector<int> all(static_cast<size_t>(8 * bytes_));
  std::iota(all.begin(), all.end(), 0);
  const size_t buckets = size_t{1} << o.key_bits;
  std::vector<uint32_t> keys(static_cast<size_t>(rows_));
  for (int t = 0; t < o.tables; ++t) {
    // Partial Fisher-Yates: the first key_bits entries are a random sample.
    for (int i = 0; i < o.key_bits; ++i) {
      const int j = rng.UniformInt(i, static_cast<int>(all.size()) - 1);
      std::swap(all[static_cast<size_t>(i)], all[static_cast<size_t>(j)]);
    }
    bits_[static_cast<size_t>(t)].assign(all.begin(), all.begin() + o.key_bits);
    std::vector<uint32_t>& off = offsets_[static_cast<size_t>(t)];
    std::vector<uint32_t>& items = items_[static_cast<size_t>(t)];
    off.assign(buckets + 1, 0);
    for (int r = 0; r < rows_; ++r) {
      keys[static_cast<size_t>(r)] = Key(data_.data() + static_cast<int64_t>(r) * words_, t);
      ++off[keys[static_cast<size_t>(r)] + 1];
    }
    for (size_t b = 0; b < buckets; ++b) off[b + 1] += off[b];
    items.resize(static_cast<size_t>(rows_));
    std::vector<uint32_t> fill(off.begin(), off.end() - 1);
    for (int r = 0; r < rows_; ++r) items[fill[keys[static_cast<size_t>(r)]]++] = static_cast<uint32_t>(r);
  }
}

void HammingLsh::Knn(const cv::Mat& query, int k, int threads,
                     std::vector<std::vector<cv::DMatch>>* out, LshQueryStats* stats) const {
  LOWVIS_CHECK_ARG(k >= 1, "k", ">= 1", k);
  LOWVIS_CHECK_ARG(threads >= 0, "threads", ">= 0 (0 = all hardware threads)", threads);
  LOWVIS_CHECK_ARG(out != nullptr, "out", "a non-null pointer", "nullptr");
  match_internal::CheckDescriptors(query, "query", cv::NORM_HAMMING);
  if (!query.empty() && rows_ > 0) {
    LOWVIS_CHECK_ARG(query.cols == bytes_, "query",
                     std::to_string(bytes_) + " columns (as the indexed train)",
                     std::to_string(query.cols) + " columns");
  }
  const int nq = query.empty() ? 0 : query.rows;
  out->assign(static_cast<size_t>(nq), {});
  if (stats != nullptr) *stats = LshQueryStats();
  if (nq == 0 || rows_ == 0) return;
  std::vector<uint64_t> qwords;
  PackHammingRows(query, &qwords);
  const int kb = options_.key_bits;
  const int t = std::max(1, std::min(ResolveThreads(threads), nq));
  const int chunk = std::max(1, (nq + 4 * t - 1) / (4 * t));
  const int chunks = (nq + chunk - 1) / chunk;
  std::atomic<int64_t> total_probes{0}, total_candidates{0};
  ParallelFor(0, chunks, t, [&](int c) {
    std::vector<uint32_t> stamp(static_cast<size_t>(rows_), 0);
    std::vector<uint32_t> cand;
    std::vector<uint32_t> dist;
    std::vector<uint64_t> keys;
    int64_t probes = 0, candidates = 0;
    uint32_t visit = 0;
    for (int q = c * chunk; q < std::min(nq, (c + 1) * chunk); ++q) {
      const uint64_t* qrow = qwords.data() + static_cast<int64_t>(q) * words_;
      ++visit;
      cand.clear();
      auto probe = [&](int table, uint32_t key) {
        const std::vector<uint32_t>& off = offsets_[static_cast<size_t>(table)];
        const std::vector<uint32_t>& items = items_[static_cast<size_t>(table)];
        ++probes;
        for (uint32_t i = off[key]; i < off[key + 1]; ++i) {
          const uint32_t r = items[i];
          if (stamp[r] != visit) {
            stamp[r] = visit;
            cand.push_back(r);
          }
        }
      };
      for (int tb = 0; tb < options_.tables; ++tb) {
        const uint32_t key = Key(qrow, tb);
        probe(tb, key);
        if (options_.probe_radius >= 1) {
          for (int i = 0; i < kb; ++i) {
            probe(tb, key ^ (1u << i));
            if (options_.probe_radius >= 2) {
              for (int j = i + 1; j < kb; ++j) probe(tb, key ^ (1u << i) ^ (1u << j));
            }
          }
        }
      }
      candidates += static_cast<int64_t>(cand.size());
      dist.resize(cand.size());
      HammingGather(data_.data(), words_, cand.data(), static_cast<int>(cand.size()), qrow, dist.data());
      keys.resize(cand.size());
      for (size_t i = 0; i < cand.size(); ++i) {
        keys[i] = (static_cast<uint64_t>(dist[i]) << 32) | cand[i];
      }
      const size_t keep = std::min(static_cast<size_t>(k), keys.size());
      std::partial_sort(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(keep), keys.end());
      std::vector<cv::DMatch>& m = (*out)[static_cast<size_t>(q)];
      m.reserve(keep);
      for (size_t j = 0; j < keep; ++j) {
        m.emplace_back(q, static_cast<int>(keys[j] & 0xffffffffu), 0, static_cast<float>(keys[j] >> 32));
      }
    }
    total_probes += probes;
    total_candidates += candidates;
  });
  if (stats != nullptr) {
    stats->probes = total_probes.load();
    stats->candidates = total_candidates.load();
  }
}

}  // namespace lowvis
