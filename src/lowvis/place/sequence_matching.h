// Sequence matching over any similarity matrix (SeqSLAM, Milford & Wyeth,
// ICRA 2012): each reference r is scored for query q by the best
// constant-velocity path of `length` frames ending at (q, r),
//   score(q, r) = max_v mean_{k=0..L-1} S[q-k][round(r - v k)],
// over velocities v (reference frames per query frame) in
// [min_velocity, max_velocity]. Causal: only the current and past queries are
// used; queries with fewer than L predecessors use the frames they have.
// Only references with the full history (r - v (L-1) >= 0 for some v) are
// compared; the others get the lowest score of the output minus 1.
// Optional local contrast enhancement (SeqSLAM): each S[q][r] is replaced by
// (S[q][r] - mean) / std over the references within +-window/2 of r.
#pragma once

#include "lowvis/place/similarity.h"

namespace lowvis {

struct SequenceMatchingOptions {
  int length = 10;             // L, frames
  double min_velocity = 0.8;
  double max_velocity = 1.25;
  int velocity_steps = 5;      // velocities sampled evenly in the range (1 = min only)
  bool contrast_enhance = false;
  int enhance_window = 10;     // references
};

// Local contrast enhancement along the reference axis.
SimilarityMatrix ContrastEnhance(const SimilarityMatrix& S, int window);

// The sequence-matching similarity matrix (same dimensions as S).
SimilarityMatrix SequenceMatch(const SimilarityMatrix& S, const SequenceMatchingOptions& options = {});

}  // namespace lowvis
