// HashSIFT (Suarez, Buenaposada, Baumela, RA-L 2021): a SIFT-style histogram
// of a rectified 32x32 patch, binarised by a learned linear projection.
//
//  1. Pyramid level l = max(0, floor(log2(s) + 0.5)) of the image (cv::pyrDown,
//     level pixel i at level-0 coordinate 2^l i), so that the sampling step
//     stays near one level pixel (anti-aliasing).
//  2. Gaussian blur, sigma from the table, of that level (cv::GaussianBlur,
//     replicated border, 8-bit) once per image; in patch mode of the 8-bit
//     patch itself, which is the same thing for a patch image.
//     Rectification (RectifyPatches): canonical pixel (u, v) samples the
//     blurred level at the frame point (patch_geometry.h) by bilinear
//     interpolation with a replicated border.
//  3. Central differences on the 30x30 interior, gx = P(x+1) - P(x-1),
//     gy = P(y-1) - P(y+1); magnitude and orientation (a polynomial atan2,
//     |error| < 2e-5 rad).
//  4. 4x4 cells of 8x8 px, 8 orientation bins, trilinear interpolation
//     (cell coordinate (x - 3.5) / 8, orientation wraps), Gaussian spatial
//     weight sigma 16 px about the patch centre (15.5, 15.5).
//  5. L2 normalise, clip at 0.2, renormalise, x512, clip to 255 (floats).
//  6. y = W [1; h]; bit k = 1 iff y_k > 0, MSB-first (bit k -> byte k/8,
//     position 7 - k%8).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/features/learned/learned_tables.h"

namespace lowvis {

// Rectified canonical patches (steps 1-2 without the blur) of `keypoints` of a CV_8UC1 image:
// *patches = CV_32FC1 (or CV_8UC1, values rounded, when `as_uint8`) with 32
// columns and 32*N rows. Every keypoint gets a patch.
void RectifyPatches(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                    double patch_scale, bool as_uint8, int threads, cv::Mat* patches);

// Steps 2-5 on one 32x32 float patch (row-major; blur in float), writing 128 floats.
void SiftPatchHistogram(const float* patch, float sigma, float* histogram);

// SIFT histograms (steps 2-5) of stacked 32x32 patches (CV_8UC1 or CV_32FC1,
// 32 x 32N): N x 128 CV_32F.
void ComputeSiftHistogramsFromPatches(const cv::Mat& patches, float sigma, int threads,
                                      cv::Mat* histograms);

// Step 6 on histograms (N x 128 CV_32F) -> N x bits/8 CV_8U.
void ProjectHashSift(const cv::Mat& histograms, const HashSiftTable& table, int threads,
                     cv::Mat* descriptors);

// The whole descriptor on keypoints of a CV_8UC1 image (rows = keypoints).
void ComputeHashSift(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                     const HashSiftTable& table, double patch_scale, int threads,
                     cv::Mat* descriptors);

// Patch mode: stacked canonical 32x32 patches (CV_8UC1, 32 x 32N) -> N rows.
void ComputeHashSiftFromPatches(const cv::Mat& patches, const HashSiftTable& table,
                                cv::Mat* descriptors);

namespace internal {
// atan2(y, x) in [0, 2 pi], polynomial approximation used by step 3
// (branch-free, so that the gradient loop vectorises).
inline float FastAtan2(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  const float a = mn / (mx + 1e-30f);
  const float s = a * a;
  // Minimax polynomial for atan on [0, 1] (|error| < 1.1e-5 rad).
  float r = a * (0.9998660f + s * (-0.3302995f + s * (0.1801410f + s * (-0.0851330f + s * 0.0208351f))));
  r = ay > ax ? 1.57079632679f - r : r;
  r = x < 0 ? 3.14159265359f - r : r;
  r = y < 0 ? 6.28318530718f - r : r;
  return r;
}
// Step 5 in place on 128 floats.
void NormalizeSift(float* h);
}  // namespace internal

}  // namespace lowvis
