// ELSED: Enhanced Line SEgment Drawing (Suárez, Buenaposada, Baumela,
// Pattern Recognition 2022, arXiv 2108.03144), written from the paper and
// docs/methods notes, with the reference implementation's defects fixed.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lowvis/lines/line_detector.h"

namespace lowvis {

// Every ELSED parameter, with the published defaults (ELSEDParams).
struct ElsedOptions {
  int gaussian_ksize = 5;                     // Gaussian pre-blur kernel size (odd); <= 2 disables the blur
  double gaussian_sigma = 1.0;                // Gaussian pre-blur sigma in pixels
  int gradient_threshold = 30;                // L1 Sobel magnitude |gx|+|gy| below which a pixel is no edge
  int anchor_threshold = 8;                   // an anchor beats both neighbours across the edge by this much
  int scan_interval = 2;                      // anchor grid step s: the reference tests every s-th row and
                                              // column; we test every (s*s)-th pixel along each edge, the
                                              // same mean density without missing ridges between grid rows
  int min_line_length = 15;                   // pixels accumulated before a line is fitted
  double line_fit_error_threshold = 0.2;      // mean squared perpendicular residual (px^2) to accept a fit
  double pixel_to_segment_distance = 1.5;     // |distance| (px) for a new pixel to be a line inlier
  int max_consecutive_outliers = 3;           // a segment stops after more consecutive outliers than this
  int window_slide = 2;                       // pixels dropped when the initial fit fails (UPM_SKIP_EDGE_PT)
  bool treat_junctions = true;                // try jumps over discontinuities (false: ELSED-NJ)
  std::vector<int> jump_lengths = {5, 7, 9};  // jump lengths tried, in pixels, ascending
  double junction_eigenvalue_ratio = 10.0;    // min lambda1/lambda2 of the structure tensor in a jump region
  double junction_angle_deg = 10.0;        // max angle between its principal direction and the segment normal
  bool validate = true;                    // final validation on gradient orientation
  double validation_threshold_rad = 0.15;  // orientation tolerance of the final validation
  int validation_endpoint_skip = 5;        // pixels ignored at each end: min(this, 10 % of the pixels)
  double endpoint_extension_px = 8.0;      // lowvis addition: max outward move of an endpoint to where
                                           // the gradient across the line halves (0 = off, as in the paper)

  // Throws std::invalid_argument naming the first field out of range.
  void Validate() const;
};

// Options of the variant without jumps (ELSED-NJ): shorter, more segments.
ElsedOptions ElsedNoJumpsOptions();

// ELSED detector. Segments are ordered by descending score (salience = number
// of orientation-validated pixels, or the length if validation is off), ties
// broken by length, then by coordinates, so the output is deterministic.
//
// Thread contract: the object owns its working buffers, which are reused across
// calls (after the first call on a given image size no buffer proportional to
// the image is allocated). One instance must not be used by two threads at the
// same time; separate instances share nothing, so detection is reentrant with
// one instance per thread.
class ElsedDetector : public LineDetector {
 public:
  explicit ElsedDetector(const ElsedOptions& options);
  ~ElsedDetector() override;
  ElsedDetector(const ElsedDetector&) = delete;
  ElsedDetector& operator=(const ElsedDetector&) = delete;

  [[nodiscard]] std::string Name() const override;
  using LineDetector::Detect;
  void Detect(const cv::Mat& image, Segments* segments) override;

  // The options this detector was created with.
  [[nodiscard]] const ElsedOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Creates an ELSED detector; throws std::invalid_argument on bad options.
std::unique_ptr<ElsedDetector> CreateElsed(const ElsedOptions& options = ElsedOptions());

}  // namespace lowvis
