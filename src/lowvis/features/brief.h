// Our BRIEF descriptor (Calonder, Lepetit, Strecha, Fua, ECCV 2010), written
// from the paper.
//
// Pattern: `bits` pairs of points (x, y) drawn i.i.d. from an isotropic
// Gaussian N(0, sigma^2), sigma = S/5 (the paper's G II), S = patch_size = 32
// canonical pixels, with a fixed seed; points are rounded to integers and
// redrawn while the smoothing box around them would leave the patch. The
// Gaussian draws use Box-Muller on raw std::mt19937_64 output, so the pattern
// is the same with every standard library.
// Smoothing: each test compares box means (box side 2*box_radius+1 = 5
// canonical pixels, the standard deviation of the paper's 9x9, sigma 2
// Gaussian at S = 48 rescaled to S = 32), from a uint32 integral image
// (exact for any image within the size limits: box sums fit in 32 bits).
// Geometry: a canonical point (u, v) maps to kp.pt + s * R * (u, v), rounded
// half up (computed as pt.x + (s cos a) u - (s sin a) v, pt.y + (s sin a) u +
// (s cos a) v), with
// s = patch_scale * kp.size / S (s = 1 when kp.size <= 0) and R the rotation by
// kp.angle when `steered` (angle < 0: none; default unsteered, as in the
// paper). The box radius becomes round(s * box_radius). Boxes are clipped to
// the image near the border (means over the clipped area; a box entirely
// outside uses the nearest image pixel), so every keypoint is described.
// Bits: bit k = 1 iff mean(box at p_k) < mean(box at q_k); MSB-first, bit k in
// byte k / 8 at position 7 - k % 8 (as BEBLID/BAD, METHODS §1.10).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lowvis/features/descriptor_extractor.h"

namespace lowvis {

struct BriefOptions {
  int bits = 256;              // 128, 256 or 512
  int patch_size = 32;         // canonical patch side S (16..128)
  int box_radius = 2;          // smoothing box half-side in canonical pixels (0..patch_size/4)
  double patch_scale = 1.0;    // window = patch_scale * kp.size (DefaultPatchScale of the detector)
  bool steered = false;        // rotate the pattern by kp.angle
  uint64_t seed = 20100905;    // pattern seed (ECCV 2010)
};

class BriefExtractor : public DescriptorExtractor {
 public:
  // One sampling test: the pair of canonical points.
  struct Test {
    int x1, y1, x2, y2;
  };
  // Throws std::invalid_argument naming the first option out of range.
  explicit BriefExtractor(const BriefOptions& options);
  std::string Name() const override { return "brief"; }
  int DescriptorBytes() const override { return options_.bits / 8; }
  int DescriptorType() const override { return CV_8U; }
  int Norm() const override;
  void Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
               cv::Mat* descriptors) const override;
  const BriefOptions& options() const { return options_; }
  // The sampling pattern, test k giving bit k.
  const std::vector<Test>& pattern() const { return pattern_; }

 private:
  BriefOptions options_;
  std::vector<Test> pattern_;
  int extent_ = 0;  // max |coordinate| of any pattern point
};

}  // namespace lowvis
