// Patch-level descriptor evaluation in the HPatches style (METHODS §4.1) on
// mined patch sets: verification (FPR at 95 % recall, AP of the pairs ranked
// by distance) and matching mAP (each reference patch matched to its nearest
// patch of a view; correct iff it is the same point; AP of the queries ranked
// by distance, averaged over image/view groups).
#pragma once

#include <opencv2/core.hpp>

#include "lowvis/train/patch_mining.h"

namespace lowvis {

struct PatchScores {
  double fpr95 = 1;            // false positive rate at 95 % recall of positives
  double verification_ap = 0;  // AP of positives among the ranked pairs
  double matching_map = 0;     // matching mAP over (image, view) groups
  int positives = 0, negatives = 0, groups = 0;
};

// Distance of rows i and j: Hamming for CV_8U descriptors, L2 for CV_32F.
double DescriptorDistance(const cv::Mat& descriptors, int i, int j);

// Scores of `descriptors` (row k = patch k of `set`) on `pairs`.
PatchScores EvaluatePatchDescriptors(const cv::Mat& descriptors, const PatchSet& set,
                                     const PatchPairs& pairs, int threads = 1);

}  // namespace lowvis
