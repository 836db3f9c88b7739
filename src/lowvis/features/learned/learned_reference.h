// Naive per-pixel references of the learned descriptors (tests only): every
// box sum is a loop over pixels with clamped coordinates, every histogram
// contribution is computed from scratch with bounds checks.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/features/learned/learned_tables.h"

namespace lowvis::reference {

cv::Mat BoxDescriptors(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                       const BoxTable& table, double patch_scale);

// 128-float histogram of a 32x32 float patch (blur, gradients, trilinear, normalisation).
std::vector<float> SiftHistogram(const cv::Mat& patch32f, float sigma);

cv::Mat HashSiftFromHistograms(const cv::Mat& histograms, const HashSiftTable& table);

}  // namespace lowvis::reference
