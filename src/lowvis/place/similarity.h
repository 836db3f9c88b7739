// The similarity matrix of place recognition: S[query][reference], higher =
// more similar. Every VPR metric (lowvis/eval/vpr_metrics.h) is computed from it.
#pragma once

#include <cstddef>
#include <vector>

namespace lowvis {

struct SimilarityMatrix {
  int queries = 0;
  int references = 0;
  std::vector<double> values;  // row-major, queries * references
  double at(int q, int r) const { return values[static_cast<size_t>(q) * references + r]; }
  double& at(int q, int r) { return values[static_cast<size_t>(q) * references + r]; }
};

}  // namespace lowvis
