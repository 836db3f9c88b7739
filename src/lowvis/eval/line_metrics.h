// Line-segment detection metrics: the YorkUrban matching protocol (Cho et al.,
// PAMI 2018 evaluator) and repeatability under a known homography.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "lowvis/lines/segment.h"

namespace lowvis {

// Thresholds of the YorkUrban line matching protocol.
struct LineMatchOptions {
  double max_center_distance_px = 1.0;  // midpoint of d to the infinite line of g
  double max_angle_deg = 5.0;           // undirected angle between d and g
  double min_coverage = 0.75;           // covered fraction of g for a true positive
};

// Length-weighted detection scores of one image (or their per-image mean).
struct LineDetectionScores {
  double precision = 0;        // covered detected length / detected length
  double recall = 0;           // length of true-positive GT / GT length
  double f_score = 0;          // 2PR/(P+R), 0 if P = R = 0
  double iou = 0;              // TP / (TP + FP + FN), lengths
  double detected_length = 0;  // sum of detected lengths (px)
  double gt_length = 0;        // sum of ground-truth lengths (px)
};

// Scores `detected` against `gt` (same image coordinates). Zero-length segments
// (shorter than 1e-6 px) are ignored on both sides.
//  - Candidate: d is a candidate for g if the perpendicular distance from d's
//    midpoint to g's infinite line is <= max_center_distance_px and the
//    undirected angle between them is <= max_angle_deg.
//  - Coverage of g: the endpoints of each candidate are projected onto g's line;
//    the union of these intervals, intersected with [0, len g], has length c_g.
//    g is a true positive iff c_g >= min_coverage * len g.
//  - recall = sum of len g over TP g / sum of len g.
//  - covered(d): the union, over the GTs g that d is a candidate for, of g's
//    endpoints projected onto d's line, intersected with [0, len d].
//    precision = sum covered(d) / sum len d.
//  - IoU = TP / (TP + FP + FN) with TP = sum of TP lengths, FN = GT length - TP,
//    FP = detected length - sum covered(d); 0 when the denominator is 0.
//  - F = 2PR / (P + R), 0 if both are 0.
// No detections gives precision 0; no ground truth gives recall 0.
LineDetectionScores ScoreLineDetection(const std::vector<Segment>& detected,
                                       const std::vector<Segment>& gt,
                                       const LineMatchOptions& options = {});

// Per-image mean of every field (F and IoU are the means of the per-image
// values, not recomputed from the mean P and R). All zero for an empty input.
LineDetectionScores MeanScores(const std::vector<LineDetectionScores>& per_image);

// Options of the homography repeatability protocol.
struct RepeatabilityOptions {
  std::vector<double> epsilons = {3, 5};  // distance thresholds (px), each >= 0
  double min_visible_fraction = 0.5;      // of a warped segment's length, in [0, 1]
};

// Repeatability and localisation error per epsilon, for the structural and the
// orthogonal distance.
struct RepeatabilityScores {
  std::vector<double> epsilons;                       // copy of the options
  std::vector<double> repeatability_structural;       // Rep-eps, structural distance
  std::vector<double> localization_error_structural;  // LE-eps (px), structural
  std::vector<double> repeatability_orthogonal;       // Rep-eps, orthogonal distance
  std::vector<double> localization_error_orthogonal;  // LE-eps (px), orthogonal
  std::vector<int> num_repeated_structural;           // repeated lines, both sides
  std::vector<int> num_repeated_orthogonal;           // repeated lines, both sides
  // ELSED's length-based repeatability (Suarez et al. 2022, Sec. 4): the
  // fraction of visible segment length, both sides, covered by segments of the
  // other image (warped) within 5 degrees and eps px of its line.
  std::vector<double> repeatability_length;
  int n1_visible = 0;  // lines of set 1 visible in image 2
  int n2_visible = 0;  // lines of set 2 visible in image 1
};

// Maps both endpoints through H. Returns std::nullopt when the segment touches
// or crosses the line at infinity (the homogeneous w of its endpoints is not
// of one strict sign), or the result is not finite. The score is kept.
std::optional<Segment> WarpSegment(const Segment& segment, const cv::Matx33d& H);

// Clips *segment to [0, w-1] x [0, h-1] (Liang-Barsky). Returns false, leaving
// *segment unchanged, when no part of it lies in the rectangle.
bool ClipSegmentToRect(Segment* segment, cv::Size size);

// Structural distance 0.5 * min(|a-a'| + |b-b'|, |a-b'| + |b-a'|): METHODS
// 4.5's d_s halved as in SOLD2, i.e. the mean endpoint distance, so that eps
// reads in pixels per endpoint.
double StructuralDistance(const Segment& l1, const Segment& l2);

// Mean of the four distances from each segment's endpoints to the other's
// infinite line, if the segments overlap (the shorter one, projected onto the
// longer one's line, overlaps the longer one by >= 50 % of the shorter one's
// length); +infinity otherwise or for a zero-length segment.
double OrthogonalDistance(const Segment& l1, const Segment& l2);

// Repeatability of segments s1 (image 1, size1) and s2 (image 2, size2) related
// by H_1to2 (x2 ~ H_1to2 x1). Each s1 segment is warped into image 2 and clipped
// to it; it is visible if the warp is valid and the clipped length is >=
// min_visible_fraction of the warped length (likewise s2 into image 1 with the
// inverse). Zero-length segments are never visible. Both sets of a comparison
// are clipped to the common area: the s1 side compares the clipped warped
// visible s1 with the visible s2 clipped to image 1's view (the clipped warped
// s2 mapped back by H_1to2), in image 2's frame; the s2 side likewise in image
// 1's frame. (So a line that leaves the common area in one image is compared
// by its common part only.)
// A line is repeated at eps if the distance to its nearest line on the other
// side is <= eps. Rep-eps = (repeated in 1 + repeated in 2) / (N1 + N2) over
// the visible lines; LE-eps = mean distance over the repeated lines. Both are 0
// when there is nothing to count. Throws std::invalid_argument for empty sizes,
// a singular H, a negative epsilon or a fraction outside [0, 1].
RepeatabilityScores LineRepeatability(const std::vector<Segment>& s1,
                                      cv::Size size1,
                                      const std::vector<Segment>& s2,
                                      cv::Size size2,
                                      const cv::Matx33d& H_1to2,
                                      const RepeatabilityOptions& options = {});

// Mean over image pairs: Rep is the mean of the per-pair values, LE the mean
// over the pairs with at least one repeated line (0 if none), counts are summed.
// All pairs must have the same epsilons (std::invalid_argument otherwise).
RepeatabilityScores MeanRepeatability(const std::vector<RepeatabilityScores>& per_pair);

}  // namespace lowvis
