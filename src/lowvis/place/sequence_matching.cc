#include "lowvis/place/sequence_matching.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lowvis/core/error.h"

namespace lowvis {

SimilarityMatrix ContrastEnhance(const SimilarityMatrix& S, int window) {
  LOWVIS_CHECK_ARG(window >= 2, "window", ">= 2", window);
  SimilarityMatrix out = S;
  const int half = window / 2;
  for (int q = 0; q < S.queries; ++q) {
    for (int r = 0; r < S.references; ++r) {
      const int lo = std::max(0, r - half), hi = std::min(S.references - 1, r + half);
      double sum = 0, sum2 = 0;
      for (int k = lo; k <= hi; ++k) {
        sum += S.at(q, k);
        sum2 += S.at(q, k) * S.at(q, k);
      }
      const double n = hi - lo + 1;
      const double mean = sum / n;
      const double sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
      out.at(q, r) = (S.at(q, r) - mean) / std::max(sd, 1e-9);
    }
  }
  return out;
}

SimilarityMatrix SequenceMatch(const SimilarityMatrix& S_in, const SequenceMatchingOptions& o) {
  LOWVIS_CHECK_ARG(o.length >= 1, "length", ">= 1", o.length);
  LOWVIS_CHECK_ARG(o.velocity_steps >= 1, "velocity_steps", ">= 1", o.velocity_steps);
  LOWVIS_CHECK_ARG(o.min_velocity > 0 && o.max_velocity >= o.min_velocity, "velocity range",
                   "0 < min_velocity <= max_velocity",
                   std::to_string(o.min_velocity) + ".." + std::to_string(o.max_velocity));
  LOWVIS_CHECK_ARG(S_in.values.size() == static_cast<size_t>(S_in.queries) * S_in.references, "S",
                   "queries * references values", S_in.values.size());
  const SimilarityMatrix S = o.contrast_enhance ? ContrastEnhance(S_in, o.enhance_window) : S_in;
  SimilarityMatrix out;
  out.queries = S.queries;
  out.references = S.references;
  out.values.assign(S.values.size(), 0.0);
  if (S.values.empty()) return out;
  std::vector<double> velocities(o.velocity_steps);
  for (int i = 0; i < o.velocity_steps; ++i) {
    velocities[i] = o.velocity_steps == 1 ? o.min_velocity
                                          : o.min_velocity + (o.max_velocity - o.min_velocity) * i / (o.velocity_steps - 1);
  }
  // Offsets round(v k) per velocity and step, precomputed.
  std::vector<int> offsets(static_cast<size_t>(o.velocity_steps) * o.length);
  for (int vi = 0; vi < o.velocity_steps; ++vi) {
    for (int k = 0; k < o.length; ++k) offsets[vi * o.length + k] = static_cast<int>(std::lround(velocities[vi] * k));
  }
  const double unset = -std::numeric_limits<double>::infinity();
  double lowest = std::numeric_limits<double>::infinity();
  for (int q = 0; q < S.queries; ++q) {
    const int L = std::min(o.length, q + 1);
    for (int r = 0; r < S.references; ++r) {
      double best = unset;
      for (int vi = 0; vi < o.velocity_steps; ++vi) {
        const int* off = &offsets[vi * o.length];
        if (r - off[o.length - 1] < 0) continue;  // no full L-frame history at this velocity
        double sum = 0;
        for (int k = 0; k < L; ++k) sum += S.at(q - k, r - off[k]);
        best = std::max(best, sum / L);
      }
      out.at(q, r) = best;
      if (best != unset) lowest = std::min(lowest, best);
    }
  }
  const double floor_value = std::isfinite(lowest) ? lowest - 1.0 : 0.0;
  for (double& v : out.values) {
    if (v == unset) v = floor_value;
  }
  return out;
}

}  // namespace lowvis
