// BEBLID (Suarez, Sfeir, Buenaposada, Baumela, PRL 2020) and BAD (the same
// authors, RA-L 2021) extraction: thresholded differences of box averages.
//
// Bit k of a keypoint, for feature k = (x1, y1, x2, y2, r, th) of the table:
//   (X1, Y1) = round(frame(x1, y1)), (X2, Y2) = round(frame(x2, y2)),
//   R = round(s * r), A = (2R + 1)^2 (patch_geometry.h),
//   S1, S2 = sums of the image over the squares of side 2R+1 centred at
//            (X1, Y1), (X2, Y2), axis-aligned in the image, reading pixels with
//            replicated borders (coordinates clamped to the image),
//   bit = 1 iff S1 - S2 <= th * A  (i.e. mean1 - mean2 <= th), exact arithmetic.
// Bits are packed MSB-first: bit k -> byte k / 8, position 7 - k % 8.
// Every keypoint is described: keypoints whose boxes all lie inside the image
// take the fast path (uint32 integral image: box sums < 2^32 always, as
// s <= 128), the others an exact replicated-border path (int64). Rows match
// keypoints one to one; images smaller than a patch are fine.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/features/learned/learned_tables.h"

namespace lowvis {

// Describes `keypoints` of a CV_8UC1 `gray` image (any ROI, non-empty when
// keypoints are given) into *descriptors (N x bits/8, CV_8U), with
// `patch_scale` the detector's DefaultPatchScale, using up to `threads` threads.
void ComputeBoxDescriptors(const cv::Mat& gray, const std::vector<cv::KeyPoint>& keypoints,
                           const BoxTable& table, double patch_scale, int threads,
                           cv::Mat* descriptors);

// Patch mode: `patches` is CV_8UC1 with 32 columns and 32*N rows (N canonical
// patches stacked vertically, keypoint at the centre, already rectified);
// *descriptors gets N rows. Identical to ComputeBoxDescriptors on each patch
// with the keypoint (15.5, 15.5), size 32, angle -1, patch scale 1.
void ComputeBoxDescriptorsFromPatches(const cv::Mat& patches, const BoxTable& table,
                                      cv::Mat* descriptors);

// The response mean(box1) - mean(box2) of feature `f` on one canonical patch
// (32x32 CV_8UC1), in grey levels; used by training.
double BoxResponse(const cv::Mat& patch, const BoxFeature& f);

}  // namespace lowvis
