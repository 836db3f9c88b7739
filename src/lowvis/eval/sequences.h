// Synthetic HPatches-style sequences from real images: a reference image and
// five views under random homographies of growing strength plus photometric
// changes (gain, bias, gamma, noise, blur). Used for descriptor training
// (METHODS §1.9) and for evaluation beyond the real sets.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/core/rng.h"

namespace lowvis {

// Ranges of the random changes; view k of 2..6 uses difficulty (k-1)/5, which
// scales the geometric ranges (view 6 reaches the full range).
struct SequenceOptions {
  double max_rotation_deg = 30;      // in-plane rotation about the centre
  double max_log2_scale = 0.5;       // scale in [2^-s, 2^s] (about 0.7 .. 1.4)
  double max_perspective = 0.35;     // |h31|, |h32| * half size (foreshortening at the border)
  double max_translation = 0.08;     // fraction of the size
  double min_area_ratio = 0.35;      // of the reference quad visible after warping
  double max_gain_change = 0.3;      // gain in [1-g, 1+g]
  double max_bias = 20;              // grey levels
  double max_log2_gamma = 0.4;       // gamma in [2^-s, 2^s]
  double max_noise_sigma = 4;        // grey levels
  double max_blur_sigma = 1.2;       // px, applied with probability 1/2
  int views = 6;                     // images per sequence, reference included (HPatches: 6)
};

// A random homography about the image centre with the given difficulty in [0, 1]:
// rotation, isotropic scale, perspective and translation drawn uniformly in the
// scaled ranges; redrawn until the warped reference rectangle is convex and its
// area inside the image is at least min_area_ratio of the image.
cv::Matx33d RandomViewHomography(cv::Size size, double difficulty, Rng& rng,
                                 const SequenceOptions& options = {});

// Random photometric change of an 8-bit image (any channel count), in place.
void RandomPhotometricChange(cv::Mat* image, Rng& rng, const SequenceOptions& options = {});

struct Sequence {
  std::vector<cv::Mat> images;   // images[0] is the reference
  std::vector<cv::Matx33d> H;    // H[k] maps images[0] to images[k]; H[0] = identity
};

// Builds one sequence from `reference` (8-bit, 1 or 3 channels); deterministic for a seed.
Sequence MakeSequence(const cv::Mat& reference, uint64_t seed, const SequenceOptions& options = {});

// Writes DIR/1.ppm .. DIR/N.ppm and DIR/H_1_2 .. DIR/H_1_N (HPatches text: 3 rows
// of 3 numbers, %.17g). DIR is created; existing files are replaced only if
// `overwrite`, otherwise IoError names the first existing one.
void WriteSequence(const std::string& dir, const Sequence& sequence, bool overwrite);

}  // namespace lowvis
