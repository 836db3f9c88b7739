// Our open training of BEBLID, BAD and HashSIFT on mined patches
// (patch_mining.h). Deterministic for a seed and independent of the thread
// count.
//  - BEBLID (PRL 2020): discrete AdaBoost over thresholded box-average
//    differences (box sides 3..15 px) with one shared weight gamma, so that
//    the descriptor is binary; each iteration draws `candidate_pairs` random
//    point pairs with every box size that fits, and finds the best threshold
//    of each in O(pairs + bins) with a histogram of signed pair weights
//    (responses quantised to 1 grey level; thresholds at half levels).
//    With hard_negatives > 0, that fraction of the negatives is re-drawn every
//    remine_every bits as the hardest of negative_candidates (a share
//    same_image_negatives, 0.5 by default, from the anchor's image) under
//    the descriptor so far, and every pair weight is reset to the boosting
//    weight of its current margin,
//    w ~ w0 exp(-gamma l (K - 2 d_Hamming)), which is what the updates give
//    a pair that was there from the start.
//  - BAD (RA-L 2021): greedy selection, one bit per iteration, of the
//    candidate and threshold that most lower a soft triplet ranking loss
//    sum softplus(lr * (d(a,p) - d(a,n))) on freshly drawn triplets whose
//    negative is the hardest of negative_candidates (256) random ones (the
//    same share from the anchor's image) under the current descriptor,
//    with anchor swap (the harder of d(a,n) and d(p,n)); responses quantised
//    to 0.1 grey level, thresholds at x.x5.
//  - HashSIFT (RA-L 2021): the projection W (bits x 129) learned by Adam on a
//    triplet hinge loss over tanh-relaxed codes (tanh in place of sign), with
//    hard-negative mining over negative_candidates random patches (256 by
//    default) and anchor swap.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "lowvis/features/learned/learned_tables.h"
#include "lowvis/train/patch_eval.h"
#include "lowvis/train/patch_mining.h"

namespace lowvis {

struct TrainingOptions {
  int bits = 256;                 // 256 or 512
  uint64_t seed = 1;              // every random choice
  int threads = 0;                // 0 = all hardware threads
  int pairs = 12000;              // positive pairs drawn from the training set (BEBLID: plus 4x negatives)
  int candidate_pairs = 100;      // box: random point pairs per iteration (x all box sizes)
  double gamma = 0;               // BEBLID shared weight (0 = 2.8 / bits)
  double hard_negatives = 0;      // BEBLID: fraction of the negatives re-mined as the hardest of
                                  // negative_candidates under the current descriptor (0 = random only)
  double positive_weight = 0.5;   // BEBLID: share of the initial weight on the positives (0.5 = class
                                  // balance; the paper's matching "-M" models: 20 % positives, uniform)
  int remine_every = 16;          // BEBLID: bits between re-minings of the hard negatives
  int threshold_steps = 1;        // BEBLID: weak-learner thresholds per gray level of the box-mean
                                  // difference (1: thresholds at k + 0.5; BAD uses 10)
  bool youden = false;            // BEBLID: select the weak learner by Youden's index (TPR - FPR
                                  // under the weights normalised per class) instead of the
                                  // weighted accuracy over both classes
  int triplets = 10000;           // BAD: triplets per iteration
  int negative_candidates = 256;  // BAD/HashSIFT: hard-negative pool per triplet
  double same_image_negatives = 0.5;  // BEBLID/BAD: share of each pool (and of BEBLID's random
                                      // negatives) drawn from the anchor's image; candidate k is
                                      // from it iff ceil((k + 1) f) > ceil(k f) (0.5: k even)
  double lr = 0.04;               // BAD: softplus slope; HashSIFT: Adam step
  int steps = 1500;               // HashSIFT: gradient steps
  int batch = 256;                // HashSIFT: triplets per step
  double margin = 0.2;            // HashSIFT: hinge margin on normalised relaxed distances
  float sigma = 0.7f;             // HashSIFT: patch blur
  int validate_every = 32;        // bits (box) or steps/16 (HashSIFT) between validation figures
  bool progress = true;           // progress bar with ETA on stderr
  void Validate() const;
};

struct TrainingLog {
  std::vector<double> loss;         // training loss after each iteration/step
  std::vector<double> loss_before;  // BAD: loss on the iteration's triplets before adding its bit
  std::vector<std::pair<int, PatchScores>> validation;  // (iteration, held-out scores)
  double seconds = 0;
};

// `validation` may be null (no held-out figures).
BoxTable TrainBeblid(const PatchSet& train,
                     const PatchSet* validation,
                     const TrainingOptions& options,
                     TrainingLog* log);
BoxTable TrainBad(const PatchSet& train,
                  const PatchSet* validation,
                  const TrainingOptions& options,
                  TrainingLog* log);
HashSiftTable TrainHashSift(const PatchSet& train,
                            const PatchSet* validation,
                            const TrainingOptions& options,
                            TrainingLog* log);

// Descriptors of the first features.size() bits on every patch of `set`
// (padded with always-zero bits to 256 or 512).
cv::Mat PartialBoxDescriptors(const PatchSet& set, const std::vector<BoxFeature>& features);

// Whether negative candidate k (k = 0, 1, ...) of a pool is drawn from the
// anchor's own image under TrainingOptions::same_image_negatives = share: the
// first n candidates hold ceil(n * share) of them, spread evenly (share 0.5:
// the even k).
bool NegativeFromAnchorImage(int k, double share);

// The validation pairs used during training and by `lowvis eval patches`.
PatchPairs ValidationPairs(const PatchSet& set, uint64_t seed);

}  // namespace lowvis
