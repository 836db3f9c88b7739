#include "lowvis/place/bow_database.h"

#include <algorithm>
#include <cmath>

#include "lowvis/core/error.h"

namespace lowvis {

uint32_t BowDatabase::Add(const BowVector& v) {
  const uint32_t id = static_cast<uint32_t>(entries_);
  for (const auto& [w, x] : v) {
    LOWVIS_CHECK_ARG(w < inverted_.size(), "word id", "< " + std::to_string(inverted_.size()), w);
    inverted_[w].emplace_back(id, x);
  }
  ++entries_;
  return id;
}

std::vector<std::pair<uint32_t, double>> BowDatabase::Query(const BowVector& v, int max_results) const {
  LOWVIS_CHECK_ARG(max_results >= 0, "max_results", ">= 0", max_results);
  std::vector<double> acc(entries_, 0.0);
  std::vector<uint32_t> touched;
  for (const auto& [w, a] : v) {
    LOWVIS_CHECK_ARG(w < inverted_.size(), "word id", "< " + std::to_string(inverted_.size()), w);
    for (const auto& [e, b] : inverted_[w]) {
      if (acc[e] == 0.0) touched.push_back(e);
      acc[e] += a + b - std::abs(a - b);
    }
  }
  std::vector<std::pair<uint32_t, double>> out;
  out.reserve(touched.size());
  for (uint32_t e : touched) {
    if (acc[e] > 0) out.emplace_back(e, 0.5 * acc[e]);
  }
  const auto better = [](const auto& x, const auto& y) { return x.second > y.second || (x.second == y.second && x.first < y.first); };
  if (static_cast<int>(out.size()) > max_results) {
    std::partial_sort(out.begin(), out.begin() + max_results, out.end(), better);
    out.resize(max_results);
  } else {
    std::sort(out.begin(), out.end(), better);
  }
  return out;
}

}  // namespace lowvis
