#include "lowvis/core/timer.h"

#include <algorithm>
#include <numeric>

namespace lowvis {

SampleStats Summarize(std::vector<double> values) {
  SampleStats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  s.count = static_cast<int>(n);
  s.min = values.front();
  s.max = values.back();
  s.median = (n % 2 == 1) ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(n);
  return s;
}

}  // namespace lowvis
