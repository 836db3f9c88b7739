#include "lowvis/train/patch_eval.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>

#include "lowvis/core/error.h"
#include "lowvis/core/parallel.h"

namespace lowvis {

double DescriptorDistance(const cv::Mat& d, int i, int j) {
  if (d.type() == CV_8U) {
    const uint8_t* a = d.ptr<uint8_t>(i);
    const uint8_t* b = d.ptr<uint8_t>(j);
    int dist = 0;
    int k = 0;
    for (; k + 8 <= d.cols; k += 8) {
      uint64_t x, y;
      std::memcpy(&x, a + k, 8);
      std::memcpy(&y, b + k, 8);
      dist += __builtin_popcountll(x ^ y);
    }
    for (; k < d.cols; ++k) dist += __builtin_popcount(static_cast<unsigned>(a[k] ^ b[k]));
    return dist;
  }
  const float* a = d.ptr<float>(i);
  const float* b = d.ptr<float>(j);
  double s = 0;
  for (int k = 0; k < d.cols; ++k) s += (a[k] - b[k]) * static_cast<double>(a[k] - b[k]);
  return std::sqrt(s);
}

namespace {

// AP of `relevant` items ranked by ascending `score`; ties are resolved
// pessimistically (precision at the end of the tie group).
double AveragePrecision(std::vector<std::pair<double, bool>> items, int total_relevant) {
  if (total_relevant == 0) return 0;
  std::sort(items.begin(), items.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  double ap = 0;
  int seen = 0, hits = 0;
  size_t i = 0;
  while (i < items.size()) {
    size_t j = i;
    int group_hits = 0;
    while (j < items.size() && items[j].first == items[i].first) group_hits += items[j++].second;
    seen += static_cast<int>(j - i);
    hits += group_hits;
    ap += group_hits * (static_cast<double>(hits) / seen);
    i = j;
  }
  return ap / total_relevant;
}

}  // namespace

PatchScores EvaluatePatchDescriptors(const cv::Mat& descriptors, const PatchSet& set,
                                     const PatchPairs& pairs, int threads) {
  LOWVIS_CHECK_ARG(descriptors.rows == set.size(), "descriptors", std::to_string(set.size()) + " rows",
                   descriptors.rows);
  LOWVIS_CHECK_ARG(descriptors.type() == CV_8U || descriptors.type() == CV_32F, "descriptors",
                   "CV_8U or CV_32F", descriptors.type());
  PatchScores s;
  // Verification.
  std::vector<std::pair<double, bool>> items;
  std::vector<double> pos_d, neg_d;
  for (int k = 0; k < pairs.size(); ++k) {
    const double d = DescriptorDistance(descriptors, pairs.a[static_cast<size_t>(k)], pairs.b[static_cast<size_t>(k)]);
    const bool pos = pairs.label[static_cast<size_t>(k)] > 0;
    items.push_back({d, pos});
    (pos ? pos_d : neg_d).push_back(d);
  }
  s.positives = static_cast<int>(pos_d.size());
  s.negatives = static_cast<int>(neg_d.size());
  if (!pos_d.empty() && !neg_d.empty()) {
    std::sort(pos_d.begin(), pos_d.end());
    const double thr = pos_d[static_cast<size_t>(std::min<double>(pos_d.size() - 1, std::ceil(0.95 * pos_d.size()) - 1))];
    const auto fp = std::count_if(neg_d.begin(), neg_d.end(), [&](double d) { return d <= thr; });
    s.fpr95 = static_cast<double>(fp) / static_cast<double>(neg_d.size());
    s.verification_ap = AveragePrecision(items, s.positives);
  }
  // Matching: groups (image, view > 0).
  std::map<std::pair<int, int>, std::vector<int>> targets;
  std::map<int, std::vector<int>> refs;  // image -> reference patches
  for (int i = 0; i < set.size(); ++i) {
    const int img = set.image[static_cast<size_t>(i)], v = set.view[static_cast<size_t>(i)];
    if (v == 0) refs[img].push_back(i);
    else targets[{img, v}].push_back(i);
  }
  std::vector<std::pair<int, int>> keys;
  for (const auto& kv : targets) keys.push_back(kv.first);
  std::vector<double> aps(keys.size(), 0.0);
  ParallelFor(0, static_cast<int>(keys.size()), threads, [&](int g) {
    const std::vector<int>& t = targets.at(keys[static_cast<size_t>(g)]);
    std::map<int, int> present;
    for (int j : t) present[set.point[static_cast<size_t>(j)]] = j;
    std::vector<std::pair<double, bool>> q;
    int nq = 0;
    for (int i : refs[keys[static_cast<size_t>(g)].first]) {
      if (!present.count(set.point[static_cast<size_t>(i)])) continue;
      ++nq;
      double best = 1e300;
      int best_j = -1;
      for (int j : t) {
        const double d = DescriptorDistance(descriptors, i, j);
        if (d < best) {
          best = d;
          best_j = j;
        }
      }
      q.push_back({best, set.point[static_cast<size_t>(best_j)] == set.point[static_cast<size_t>(i)]});
    }
    aps[static_cast<size_t>(g)] = AveragePrecision(q, nq);
  });
  s.groups = static_cast<int>(keys.size());
  if (!aps.empty()) s.matching_map = std::accumulate(aps.begin(), aps.end(), 0.0) / static_cast<double>(aps.size());
  return s;
}

}  // namespace lowvis
