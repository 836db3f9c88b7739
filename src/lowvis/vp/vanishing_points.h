// Vanishing points, zenith and horizon from line segments or full lines.
//
// Calibrated case (known pinhole K): a Manhattan frame, three orthogonal VP
// directions, from minimal samples in MSAC (Torr & Zisserman, CVIU 2000): two
// lines give the first direction d1 = n_i x n_j (n: unit normal of a line's
// interpretation plane, n = K^T l), a third line gives d2 = d1 x n_k and
// d3 = d1 x d2. The best frame is refined by weighted least squares on
// sum w_i (n_i . d_j)^2 over the rotation (Gauss-Newton on SO(3)), with
// length x Tukey weights, alternating with the line assignment.
//
// Uncalibrated case: two or more VPs by sequential 2-line MSAC (RANSAC:
// Fischler & Bolles, CACM 1981; sequential multi-model extraction: Vincent &
// Laganiere, ISPA 2001): each round takes the VP of two sampled lines with the
// lowest truncated cost over the lines not yet explained, refines it by
// weighted least squares and removes its inliers. Lines are conditioned with
// a nominal camera (focal max(W, H), principal point at the image centre).
// Then (self_calibrate, the default) the focal length is estimated from pairs
// of these VPs assumed orthogonal, f^2 = -(v_i - c).(v_j - c) with the
// principal point c at the image centre (Caprile & Torre, IJCV 1990), and a
// Manhattan frame is fitted as in the calibrated case for each candidate
// focal (the nominal one included); the candidate with the lowest image-angle
// cost wins. Without self-calibration (or when it fails) the horizon is
// perpendicular to the direction from the image centre to the zenith VP and
// passes through the horizontal VPs.
//
// Horizon (calibrated and self-calibrated): the line through the two
// horizontal VPs, each refined without the orthogonality constraint (the
// YorkUrban ground-truth definition), else the vanishing line K^-T d_zenith.
//
// FSG: the estimators take the lines to score and refine, and optionally the
// lines to draw the minimal samples from (FSG's full lines: long lines give
// better hypotheses, while the short segments keep their evidence).
//
// Units: pixels with pixel centres at integer coordinates (the centre of the
// top-left pixel is (0, 0)), x right, y down; camera frame x right, y down,
// z forward (so image point ~ K d). Angles in the options are in degrees.
//
// Thread contract: VpEstimator owns reusable working buffers; one instance
// must not be used by two threads at once, separate instances share nothing.
// Results are deterministic for a given seed. LabelSegments is reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/lines/segment.h"

namespace lowvis {

// Pinhole intrinsics in pixels (pixel centres at integer coordinates).
struct PinholeCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// Options of the estimator, with the defaults used by `lowvis vp`.
struct VpOptions {
  double min_line_length_px = 20;    // shorter lines are not used (their label is -1)
  int max_lines = 300;               // at most this many of the longest lines are used
  int sample_lines = 120;            // minimal samples are drawn from the longest this many
  double inlier_threshold_deg = 1.5; // MSAC truncation: angle between a VP direction and a
                                     // line's interpretation plane
  int min_iterations = 30;           // MSAC iterations before early termination may stop it
  int max_iterations = 400;          // hard bound on MSAC iterations (per VP when uncalibrated)
  double confidence = 0.999;         // early termination: P(an all-inlier sample was drawn)
  int refine_rounds = 3;             // weighted least-squares / relabelling rounds
  double label_threshold_deg = 2.0;  // a segment belongs to a VP if the angle between it and the
                                     // line from its midpoint to the VP is at most this
  bool horizon_from_free_vps = true; // calibrated: horizon through the two horizontal VPs refined
                                     // without the orthogonality constraint (YorkUrban's definition);
                                     // false: the vanishing line K^-T d of the zenith direction
  int max_vps = 3;                   // uncalibrated: most VPs extracted
  bool self_calibrate = true;        // uncalibrated: estimate the focal length (principal point at
                                     // the centre) from pairs of VPs assumed orthogonal, then fit a
                                     // Manhattan frame; the candidate with the lowest image-angle
                                     // cost wins (false: the sequential VPs are the result)
  int max_focal_candidates = 4;      // uncalibrated: focal candidates tried (nominal max(W, H) first)
  bool uncalibrated_horizon_through_vps = true;  // uncalibrated: with two horizontal VPs whose
                                     // line is within 15 deg of perpendicular to the zenith
                                     // direction, the horizon is that line
  int min_vp_lines = 4;              // uncalibrated: a VP needs this many inlier lines
  double min_vp_separation_deg = 5;  // uncalibrated: a new VP this close to an earlier one is dropped
  uint64_t seed = 1;                 // MSAC sampling seed

  // Throws std::invalid_argument naming the first field out of range.
  void Validate() const;
};

// Outcome of an estimation.
enum class VpStatus {
  kOk,           // VPs found (calibrated and self-calibrated: 3; sequential: >= 1)
  kTooFewLines,  // fewer usable lines than a minimal sample needs: nothing estimated
  kNoConsensus,  // every sample was degenerate or no VP had enough support
};

// "ok", "too_few_lines" or "no_consensus".
std::string ToString(VpStatus status);

// One vanishing point.
struct VanishingPoint {
  cv::Vec3d point;      // homogeneous image point (x, y, w), unit norm, w >= 0; w == 0 is a point
                        // at infinity in image direction (x, y)
  cv::Vec3d direction;  // calibrated: unit direction in the camera frame with z >= 0
                        // (point ~ K direction); uncalibrated: (0, 0, 0)
  double support = 0;   // total length (px) of the used lines assigned to it
  int lines = 0;        // number of used lines assigned to it
};

// The result for one image.
struct VpResult {
  VpStatus status = VpStatus::kTooFewLines;
  bool calibrated = false;
  std::vector<VanishingPoint> vps;  // calibrated or self-calibrated: 3, ordered by support;
                                    // sequential uncalibrated: in extraction order
  int zenith = -1;                  // index into vps of the vertical VP, -1 if none
  bool has_horizon = false;
  cv::Vec3d horizon{0, 0, 0};       // a x + b y + c = 0, a^2 + b^2 = 1, b >= 0 (pixels)
  std::vector<int> labels;          // per input line: index into vps, or -1 (outlier / unused)
  double focal_estimate = 0;        // uncalibrated with self-calibration: the focal length used (px)
};

// Labels each segment with the VP it points to: the VP with the smallest angle
// between the segment and the line from its midpoint to the VP, if that angle
// is at most `threshold_deg`; otherwise -1 (also for zero-length segments).
void LabelSegments(const Segments& segments, const std::vector<VanishingPoint>& vps,
                   double threshold_deg, std::vector<int>* labels);

// The VP estimator.
class VpEstimator {
 public:
  explicit VpEstimator(const VpOptions& options = VpOptions());

  // Manhattan frame with known intrinsics (fx, fy > 0). Too few lines give a
  // result with status kTooFewLines, never an exception; bad arguments
  // (null result, non-positive focal, negative size) throw std::invalid_argument.
  //
  // `hypothesis_lines`, when given, are the lines MSAC draws its minimal
  // samples from (e.g. FSG's full lines: long lines give better hypotheses),
  // while scoring, refinement and labels use `lines` (e.g. the segments).
  void EstimateCalibrated(const Segments& lines, cv::Size image_size, const PinholeCamera& camera,
                          VpResult* result, const Segments* hypothesis_lines = nullptr);

  // Two or more VPs without intrinsics (sequential 2-line MSAC).
  // `hypothesis_lines` as in EstimateCalibrated.
  void EstimateUncalibrated(const Segments& lines, cv::Size image_size, VpResult* result,
                            const Segments* hypothesis_lines = nullptr);

  const VpOptions& options() const { return options_; }

 private:
  // Sequential 2-line MSAC under the nominal camera, with the heuristic horizon.
  void SequentialVps(const Segments& lines, cv::Size image_size, VpResult* result,
                     const Segments* hypothesis_lines);
  // Fills the sampling pool p*_ from the hypothesis lines (or the longest used lines).
  void FillPool(const Segments* hypotheses, const PinholeCamera& camera, int m);
  // Sum over the used lines of length * min(angle to the nearest VP, threshold)^2
  // (image angles in radians): a cost that does not depend on the intrinsics.
  double ImageAngleCost(const Segments& lines, const std::vector<VanishingPoint>& vps) const;
  // Fills the used-line buffers; returns their count.
  int SelectLines(const Segments& lines, const PinholeCamera& camera);

  VpOptions options_;
  std::vector<int> order_, index_;             // selected lines (longest first) -> input index
  std::vector<float> nx_, ny_, nz_, w_;        // unit interpretation-plane normals and weights
  std::vector<int> assign_;                    // per used line: VP or -1
  std::vector<int> pool_order_;                // hypothesis lines, longest first
  std::vector<float> px_, py_, pz_;            // sampling pool normals
};

}  // namespace lowvis
