// Local-feature matching metrics under a ground-truth homography (METHODS §4;
// the image-pair protocol of D2-Net / HPatches "full image" evaluations):
// mean matching accuracy (MMA) at thresholds, matching score, ranked-match
// average precision, and homography accuracy from the corner error.
// A match (query = image 1, train = image 2) is correct when the distance
// between H_gt(p1) and p2 is strictly below the threshold. Pure and reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/types.hpp>

namespace lowvis {

struct MatchingMetricOptions {
  std::vector<double> thresholds_px = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};  // MMA curve
  double correct_px = 3.0;                       // "correct" for counts, score and AP
  std::vector<double> corner_thresholds_px = {1, 3, 5};  // homography accuracy
};

// ||H p1 - p2|| for every match (queryIdx into kps1, trainIdx into kps2).
// Indices out of range throw std::invalid_argument.
std::vector<double> MatchReprojectionErrors(const std::vector<cv::KeyPoint>& kps1,
                                            const std::vector<cv::KeyPoint>& kps2,
                                            const std::vector<cv::DMatch>& matches,
                                            const cv::Matx33d& H);

// Keypoints of image 1 whose projection by H lies inside image 2
// ([-0.5, w-0.5) x [-0.5, h-0.5)), and of image 2 whose projection by H^-1
// lies inside image 1; returns the smaller count (the matching-score
// denominator of Mikolajczyk & Schmid / HPatches).
int CountCovisible(const std::vector<cv::KeyPoint>& kps1, cv::Size size1,
                   const std::vector<cv::KeyPoint>& kps2, cv::Size size2, const cv::Matx33d& H);

// Ground-truth correspondences: keypoints of image 1 that have at least one
// keypoint of image 2 closer than `radius_px` to their projection, capped at
// the number of keypoints of image 2. The recall denominator of RankedMatchAp.
int CountCorrespondences(const std::vector<cv::KeyPoint>& kps1, const std::vector<cv::KeyPoint>& kps2,
                         const cv::Matx33d& H, double radius_px);

// Average precision of matches ranked by ascending descriptor distance (ties
// keep the input order): sum over correct matches at rank r of precision@r,
// divided by `positives` (clamped to at least the number of correct matches).
// 0 when there is no correct match. This is the area under the
// precision-recall curve with recall = correct so far / positives.
double RankedMatchAp(const std::vector<float>& distances, const std::vector<uint8_t>& correct,
                     int positives);

// Everything measured on one image pair.
struct PairMatchingResult {
  std::string name;
  int keypoints1 = 0;
  int keypoints2 = 0;
  int covisible = 0;         // CountCovisible
  int correspondences = 0;   // CountCorrespondences at correct_px
  int matches = 0;
  int correct = 0;           // error < correct_px
  std::vector<double> mma;   // per thresholds_px; 0 with no matches
  double matching_score = 0; // correct / covisible (0 when covisible == 0)
  double ap = 0;             // RankedMatchAp with positives = correspondences
  // Filled by the caller from its robust estimate (inf when it failed).
  double corner_error_px = 0;
  int inliers = 0;
  double ms = 0;             // detect + describe of both images + match
};

// Fills every field but corner_error_px, inliers and ms.
PairMatchingResult EvaluatePairMatches(const std::vector<cv::KeyPoint>& kps1, cv::Size size1,
                                       const std::vector<cv::KeyPoint>& kps2, cv::Size size2,
                                       const std::vector<cv::DMatch>& matches, const cv::Matx33d& H,
                                       const MatchingMetricOptions& options = {});

// Means over pairs (the tables of the papers).
struct MatchingSummary {
  int pairs = 0;
  std::vector<double> mma;             // mean MMA per threshold
  double matching_score = 0;
  std::vector<double> homography_acc;  // fraction of pairs with corner error <= each threshold
  double map = 0;
  double inliers = 0;
  double matches = 0;
  double correct = 0;
  double keypoints = 0;                // mean of keypoints1 and keypoints2
  double ms_per_image = 0;             // mean ms / 2
};
MatchingSummary SummarizeMatching(const std::vector<PairMatchingResult>& pairs,
                                  const MatchingMetricOptions& options = {});

// The mean over pairs of a[i] - b[i] (e.g. one descriptor's MMA@3 minus
// ORB's on the same image pairs) with a paired percentile bootstrap
// interval: `resamples` draws of the pairs with replacement (seeded), lo and
// hi the nearest-rank (1 - confidence) / 2 and (1 + confidence) / 2
// quantiles of the resampled means. Says how far a margin measured on a few
// pairs can be trusted. Empty input: pairs 0 and NaN values; a non-finite
// value or sizes that differ: std::invalid_argument.
struct MarginInterval {
  int pairs = 0;
  double margin = 0;
  double lo = 0;
  double hi = 0;
};
MarginInterval PairedBootstrapMargin(const std::vector<double>& a,
                                     const std::vector<double>& b,
                                     double confidence = 0.95,
                                     int resamples = 20000,
                                     uint64_t seed = 1);

}  // namespace lowvis
