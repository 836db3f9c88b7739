#include "lowvis/place/feature_repository.h"

#include <algorithm>
#include <numeric>
#include <string>

#include "lowvis/core/error.h"
#include "lowvis/core/rng.h"
#include "lowvis/match/hamming.h"

namespace lowvis {

FeatureRepository::FeatureRepository(FeatureRepositoryOptions o) : options_(o) {
  LOWVIS_CHECK_ARG(o.tables >= 1 && o.tables <= 64, "options.tables", "1..64", o.tables);
  LOWVIS_CHECK_ARG(o.key_bits >= 1 && o.key_bits <= 32, "options.key_bits", "1..32", o.key_bits);
  LOWVIS_CHECK_ARG(o.probe_radius >= 0 && o.probe_radius <= 2, "options.probe_radius", "0..2", o.probe_radius);
  LOWVIS_CHECK_ARG(o.max_distance >= 1, "options.max_distance", ">= 1", o.max_distance);
  LOWVIS_CHECK_ARG(o.min_set_bits_per_byte >= 0 && o.min_set_bits_per_byte < 8, "options.min_set_bits_per_byte",
                   "0..7", o.min_set_bits_per_byte);
}

const std::vector<uint32_t>& FeatureRepository::Links(size_t entry) const {
  LOWVIS_CHECK_ARG(entry < links_.size(), "entry", "< " + std::to_string(links_.size()), entry);
  return links_[entry];
}

void FeatureRepository::CheckQuery(const cv::Mat& d) const {
  if (d.empty()) return;
  LOWVIS_CHECK_ARG(d.type() == CV_8UC1 && d.dims == 2, "descriptors", "CV_8UC1 rows (binary descriptors)",
                   "type " + std::to_string(d.type()));
  if (bytes_ > 0) {
    LOWVIS_CHECK_ARG(d.cols == bytes_, "descriptors",
                     std::to_string(bytes_) + " bytes per row (as the repository)", d.cols);
  }
}

void FeatureRepository::CheckDescriptors(const cv::Mat& d, bool inserting) {
  CheckQuery(d);
  if (d.empty() || bytes_ > 0 || !inserting) return;
  LOWVIS_CHECK_ARG(options_.key_bits <= 8 * d.cols, "options.key_bits",
                   "<= the descriptor's " + std::to_string(8 * d.cols) + " bits", options_.key_bits);
  bytes_ = d.cols;
  words_ = HammingWords(bytes_);
  Rng rng(options_.seed);
  std::vector<int> all(static_cast<size_t>(8 * bytes_));
  std::iota(all.begin(), all.end(), 0);
  bits_.assign(static_cast<size_t>(options_.tables), {});
  buckets_.assign(static_cast<size_t>(options_.tables), {});
  for (auto& b : bits_) {
    std::shuffle(all.begin(), all.end(), rng.engine());
    b.assign(all.begin(), all.begin() + options_.key_bits);
  }
}

uint32_t FeatureRepository::Key(const uint64_t* row, int table) const {
  return SampledBitsKey(row, bits_[static_cast<size_t>(table)]);
}

bool FeatureRepository::NearEmpty(const uint64_t* row) const {
  if (options_.min_set_bits_per_byte == 0) return false;
  int ones = 0;
  for (int w = 0; w < words_; ++w) ones += __builtin_popcountll(row[w]);
  return ones <= options_.min_set_bits_per_byte * bytes_;
}

std::vector<int64_t> FeatureRepository::NearestEntries(const cv::Mat& descriptors) const {
  const int n = descriptors.empty() ? 0 : descriptors.rows;
  std::vector<int64_t> nearest(static_cast<size_t>(n), -1);
  if (n == 0 || bytes_ == 0) return nearest;  // nothing indexed yet
  std::vector<uint64_t> q;
  PackHammingRows(descriptors, &q);
  std::vector<uint32_t> cand, dist;
  const int kb = options_.key_bits;
  for (int r = 0; r < n; ++r) {
    const uint64_t* row = q.data() + static_cast<size_t>(r) * words_;
    if (NearEmpty(row)) {
      nearest[static_cast<size_t>(r)] = -2;
      continue;
    }
    cand.clear();
    for (int t = 0; t < options_.tables; ++t) {
      const auto& table = buckets_[static_cast<size_t>(t)];
      const uint32_t key = Key(row, t);
      auto probe = [&](uint32_t k) {
        const auto it = table.find(k);
        if (it != table.end()) cand.insert(cand.end(), it->second.begin(), it->second.end());
      };
      probe(key);
      if (options_.probe_radius >= 1) {
        for (int i = 0; i < kb; ++i) {
          probe(key ^ (1u << i));
          if (options_.probe_radius >= 2) {
            for (int j = i + 1; j < kb; ++j) probe(key ^ (1u << i) ^ (1u << j));
          }
        }
      }
    }
    if (cand.empty()) continue;
    std::sort(cand.begin(), cand.end());
    cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
    dist.resize(cand.size());
    HammingGather(data_.data(), words_, cand.data(), static_cast<int>(cand.size()), row, dist.data());
    uint32_t best = 0, best_d = ~0u;
    for (size_t i = 0; i < cand.size(); ++i) {
      if (dist[i] < best_d) {  // ascending ids: ties keep the older entry
        best_d = dist[i];
        best = cand[i];
      }
    }
    if (best_d < static_cast<uint32_t>(options_.max_distance)) nearest[static_cast<size_t>(r)] = best;
  }
  return nearest;
}

std::vector<int> FeatureRepository::Votes(const cv::Mat& descriptors, size_t num_places) const {
  CheckQuery(descriptors);
  std::vector<int> votes(num_places, 0);
  for (int64_t e : NearestEntries(descriptors)) {
    if (e < 0) continue;
    for (uint32_t p : links_[static_cast<size_t>(e)]) {
      if (p < num_places) ++votes[p];
    }
  }
  return votes;
}

std::vector<PlaceVote> FeatureRepository::Rank(const std::vector<int64_t>& nearest, int max_results) const {
  std::unordered_map<uint32_t, int> votes;
  for (int64_t e : nearest) {
    if (e < 0) continue;
    for (uint32_t p : links_[static_cast<size_t>(e)]) ++votes[p];
  }
  std::vector<PlaceVote> out;
  for (const auto& [p, v] : votes) {
    if (v >= options_.min_votes) out.push_back({p, v});
  }
  std::sort(out.begin(), out.end(),
            [](const PlaceVote& a, const PlaceVote& b) { return a.votes > b.votes || (a.votes == b.votes && a.place < b.place); });
  if (max_results >= 0 && out.size() > static_cast<size_t>(max_results)) out.resize(static_cast<size_t>(max_results));
  return out;
}

std::vector<PlaceVote> FeatureRepository::Query(const cv::Mat& descriptors, int max_results) const {
  CheckQuery(descriptors);
  return Rank(NearestEntries(descriptors), max_results);
}

std::vector<PlaceVote> FeatureRepository::QueryAndInsert(uint32_t place, const cv::Mat& descriptors, int max_results,
                                                         RepositoryUpdate* update) {
  CheckDescriptors(descriptors, true);
  const std::vector<int64_t> nearest = NearestEntries(descriptors);
  std::vector<PlaceVote> ranked = Rank(nearest, max_results);
  RepositoryUpdate u;
  std::vector<uint64_t> q;
  PackHammingRows(descriptors, &q);
  for (size_t r = 0; r < nearest.size(); ++r) {
    const int64_t e = nearest[r];
    if (e == -2) {
      ++u.skipped;
    } else if (e >= 0) {
      std::vector<uint32_t>& l = links_[static_cast<size_t>(e)];
      if (std::find(l.begin(), l.end(), place) == l.end()) l.push_back(place);
      ++u.matched;
    } else {
      const uint32_t id = static_cast<uint32_t>(links_.size());
      const uint64_t* row = q.data() + r * static_cast<size_t>(words_);
      data_.insert(data_.end(), row, row + words_);
      links_.push_back({place});
      for (int t = 0; t < options_.tables; ++t) buckets_[static_cast<size_t>(t)][Key(row, t)].push_back(id);
      ++u.added;
    }
  }
  if (update != nullptr) *update = u;
  return ranked;
}

RepositoryUpdate FeatureRepository::Insert(uint32_t place, const cv::Mat& descriptors) {
  RepositoryUpdate u;
  QueryAndInsert(place, descriptors, 0, &u);
  return u;
}

}  // namespace lowvis
