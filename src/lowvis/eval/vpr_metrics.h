// Visual place recognition metrics, all computed from one similarity matrix
// S[query][reference] (higher = more similar) and the ground truth (for each
// query, the references that count as the same place). Both conventions of the
// field are implemented and named explicitly (../shared/docs/SLAM_VPR.md §4):
//  - VPR-Bench (Zaffar et al., IJCV 2021): top-1 decisions ranked by their
//    score; sklearn's precision_recall_curve, so recall is normalised by the
//    number of correctly matched queries; AUC-PR, extended precision (EP),
//    recall at 100 % precision, RecallRate@N;
//  - VPR_Tutorial (Schubert et al., RAM 2024): createPR with 100 linearly
//    spaced thresholds, "single" (one decision per query, GTP = queries with a
//    true reference) or "multi" (every matrix entry is a decision, GTP = true
//    entries); AUC = trapezoid over (R, P) with the (0, 1) start point;
//  - the exact variant of the tutorial curves: every distinct score is a
//    threshold (n_thresholds = 0), so R@100P is not quantised.
// Pure and reentrant.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "lowvis/place/similarity.h"

namespace lowvis {

// For each query, the acceptable reference indices.
using PlaceGroundTruth = std::vector<std::vector<int>>;

// Checks sizes and index ranges; std::invalid_argument naming the problem.
void CheckPlaceInputs(const SimilarityMatrix& S, const PlaceGroundTruth& gt);

// A precision-recall curve as parallel arrays, in the order the convention
// produces them (VPR-Bench: decreasing recall ending at (R=0, P=1); tutorial:
// increasing recall starting at (R=0, P=1)).
struct PrCurve {
  std::vector<double> precision;
  std::vector<double> recall;
};

// The best reference of each query (ties: the lowest index) and its score.
std::vector<int> TopReference(const SimilarityMatrix& S);

// Fraction of queries (with at least one true reference) that have a true
// reference among their N most similar references. Ties rank the lower
// reference index first.
double RecallAtN(const SimilarityMatrix& S, const PlaceGroundTruth& gt, int n);

// VPR-Bench: the PR curve of the top-1 decisions (sklearn convention).
PrCurve VprBenchPrCurve(const SimilarityMatrix& S, const PlaceGroundTruth& gt);

// sklearn.metrics.auc over a monotonic recall axis (trapezoid, positive area).
double AucTrapezoid(const std::vector<double>& recall, const std::vector<double>& precision);

enum class TutorialMatching { kSingle, kMulti };

// VPR_Tutorial createPR; n_thresholds = 0 gives the exact all-threshold variant.
PrCurve TutorialPrCurve(const SimilarityMatrix& S, const PlaceGroundTruth& gt,
                        TutorialMatching matching, int n_thresholds = 100);

// The largest recall among curve points with precision exactly 1 (0 if none).
double RecallAt100Precision(const PrCurve& curve);

// Every metric of `lowvis place metrics`.
struct PlaceMetrics {
  double recall_at_1 = 0, recall_at_5 = 0, recall_at_10 = 0, recall_at_20 = 0;
  double auc_pr_vprbench = 0;
  double extended_precision = 0;  // (P_R0 + R_P100) / 2, 0 when P_R0 < 1
  double r_at_100p_vprbench = 0;
  double auc_pr_tutorial_single = 0, r_at_100p_tutorial_single = 0;
  double auc_pr_tutorial_multi = 0, r_at_100p_tutorial_multi = 0;
  double auc_pr_exact_single = 0, r_at_100p_exact_single = 0;
};

PlaceMetrics ComputePlaceMetrics(const SimilarityMatrix& S, const PlaceGroundTruth& gt);

// Readers. Scores CSV: one row per query of comma-separated numbers, '#'
// comment lines; all rows the same length. Ground-truth CSV: lines
// "query_index,ref ref ref" ('#' comments), query indices 0..Q-1 each once.
// IoError names the path and line of any problem.
SimilarityMatrix ReadSimilarityCsv(const std::string& path);
PlaceGroundTruth ReadPlaceGroundTruthCsv(const std::string& path);

}  // namespace lowvis
