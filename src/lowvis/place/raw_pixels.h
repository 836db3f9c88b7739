// SeqSLAM-style raw-pixel descriptor (Milford & Wyeth, ICRA 2012): the grey
// image downsampled to a thumbnail and patch-normalised (each patch to zero
// mean and unit standard deviation), compared by the sum of absolute
// differences.
//
// The rule for flat or dark patches: patch normalisation would turn a patch
// whose standard deviation is below `min_patch_std` grey levels into a
// near-zero vector that is close to everything (on Nordland one black frame
// would become every query's top-1). Such pixels are marked invalid (NaN) and
// ignored by the SAD; a pair with fewer than half of its pixels valid in both
// gets kSadNoInformation, the lowest similarity.
#pragma once

#include <opencv2/core.hpp>

namespace lowvis {

struct RawPixelOptions {
  cv::Size size{64, 32};     // thumbnail (width, height), INTER_AREA
  int patch = 8;             // patch side for the normalisation
  double min_patch_std = 2;  // grey levels; flatter patches are invalid
  double clip = 3;           // normalised values are clipped to [-clip, clip]
};

// One CV_32F row of size.area() values (NaN = invalid pixel).
void ComputeRawPixels(const cv::Mat& image, const RawPixelOptions& options, cv::Mat* descriptor);

}  // namespace lowvis
