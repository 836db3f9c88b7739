// Gist (Oliva & Torralba, IJCV 2001), as in their reference description:
// the image resized to a square (stretched, or centre-cropped), its range
// stretched to [0, 255], whitened and
// contrast-normalised (log, high-pass by a Gaussian of fc = 4 cycles, local
// standard deviation), filtered by a bank of Gabor-like transfer functions in
// the frequency domain (scales x orientations), and the magnitude of each
// response averaged over a grid x grid of blocks. Dimensions: grid^2 x
// filters x channels (3 scales with 8, 8, 4 orientations on a 4x4 grid in
// colour: 960, the source paper's setting).
// Reentrant: Compute is const; the filter bank is built once.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

struct GistOptions {
  std::vector<int> orientations_per_scale = {8, 8, 4};
  int grid = 4;          // blocks per side
  int image_size = 128;  // the square the image is resized and cropped to
  bool colour = true;    // 3 channels (BGR); grey input is replicated
  bool crop = false;     // true: keep the aspect ratio and crop the centre square; false: stretch
                         // (stretching keeps the whole view: corridor R@1 0.63 vs 0.44 cropped)
};

class Gist {
 public:
  explicit Gist(const GistOptions& options);
  int Dimensions() const;
  // One CV_32F row (not normalised) from an 8-bit gray/BGR/BGRA image.
  void Compute(const cv::Mat& image, cv::Mat* descriptor) const;

 private:
  GistOptions options_;
  int boundary_ = 0;               // symmetric padding before filtering
  std::vector<cv::Mat> filters_;   // CV_32FC2 transfer functions (DFT layout)
  cv::Mat prefilter_;              // CV_32FC2 Gaussian low-pass (DFT layout)
};

}  // namespace lowvis
