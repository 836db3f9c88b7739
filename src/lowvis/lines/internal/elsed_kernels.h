// ELSED's image kernels, exposed for tests and Google Benchmark.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis::internal {

// Gradient planes of one image, row-major with stride `width`.
struct GradientPlanes {
  int width = 0;
  int height = 0;
  std::vector<int16_t> dx;  // 3x3 Sobel x derivative (replicated border)
  std::vector<int16_t> dy;  // 3x3 Sobel y derivative (replicated border)
  std::vector<int16_t> g;   // |dx|+|dy|, set to 0 where below the gradient threshold

  // Resizes the planes (keeps capacity, so no reallocation for a same-size image).
  void Resize(int w, int h);
};

// Computes Sobel dx, dy and the thresholded L1 magnitude of a CV_8UC1 image
// with at least one pixel. Fused single pass over the rows.
void ComputeGradients(const cv::Mat& gray, int gradient_threshold, GradientPlanes* planes);

// Appends to `anchors` the linear indices (y*width+x) of the anchor pixels,
// scanning rows y = 1, 1+s, ... and columns x = 1, 1+s, ... (row-major). A
// pixel with g > 0 whose edge runs vertically (|dx| >= |dy|) is an anchor if it
// beats its left and right neighbours by `threshold`; otherwise its upper and
// lower neighbours. If none is found the threshold is halved down to 0.
// `row_flags` is a scratch buffer (resized to the width, reused across calls).
void FindAnchors(const GradientPlanes& planes,
                 int threshold,
                 int scan_interval,
                 std::vector<uint8_t>* row_flags,
                 std::vector<int32_t>* anchors);

}  // namespace lowvis::internal
