// ELSED's image kernels, exposed for tests and Google Benchmark.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "lowvis/lines/internal/elsed_validate.h"

namespace lowvis::internal {

// Gradient planes of one image, row-major with stride `width`.
struct GradientPlanes {
  int width = 0;
  int height = 0;
  std::vector<int16_t> dx;        // 3x3 Sobel x derivative (replicated border)
  std::vector<int16_t> dy;        // 3x3 Sobel y derivative (replicated border)
  std::vector<int16_t> g;         // |dx|+|dy|, set to 0 where below the gradient threshold
  std::vector<uint8_t> vertical;  // IsVerticalEdge(dx, dy): 1 or 0

  // Resizes the planes (keeps capacity, so no reallocation for a same-size image).
  void Resize(int w, int h);
};

// Computes Sobel dx, dy, the thresholded L1 magnitude and the edge axis of a
// CV_8UC1 image (empty planes for an empty image). Fused single pass over the
// rows.
void ComputeGradients(const cv::Mat& gray, int gradient_threshold, GradientPlanes* planes);

// Scratch rows of ComputeBlurredGradients, reused across calls.
struct BlurRows {
  std::vector<uint16_t> columns;  // vertical pass of one row, 2 replicated entries each side
  std::vector<uint8_t> rows;      // three blurred rows (a ring)
};

// The 5x5 Gaussian blur with sigma 1 and a replicated border, then
// ComputeGradients of the blurred image, in one pass over the rows: each
// blurred row is made once, into a ring of three, and the blurred image is
// never stored. Bit for bit cv::GaussianBlur(gray, out, {5, 5}, 1.0, 1.0,
// BORDER_REPLICATE) (OpenCV's fixed-point path for 8-bit images: the kernel
// [14 62 104 62 14] / 256 along both axes, exact integer sums, rounded half
// up) followed by ComputeGradients; empty planes for an empty image.
void ComputeBlurredGradients(const cv::Mat& gray,
                             int gradient_threshold,
                             BlurRows* scratch,
                             GradientPlanes* planes);

// True if the edge at a pixel with Sobel derivatives (dx, dy) runs vertically
// (it is followed up/down and its anchor test compares left/right): |dx| > |dy|,
// or |dx| == |dy| with dx and dy of one sign. The tie rule keeps the label
// equivariant under 90-degree rotations, which map (dx, dy) to (-dy, dx).
inline bool IsVerticalEdge(int dx, int dy) {
  const int ax = dx < 0 ? -dx : dx, ay = dy < 0 ? -dy : dy;
  return (ax > ay) | ((ax == ay) & ((dx ^ dy) >= 0));
}

// Appends to `anchors` the linear indices (y*width+x) of the anchor pixels. A
// pixel with g > 0 whose edge runs vertically (IsVerticalEdge) is an anchor if
// it beats its left and right neighbours by `threshold`; otherwise its upper
// and lower neighbours. With s = scan_interval and m = s*s, anchors of
// horizontal edges are taken on every m-th column of every row, and anchors
// of vertical edges on every m-th row of every column, the grid phase being
// that of the image centre ((w-1)/2, (h-1)/2). So every edge is sampled every
// m pixels along its length, whatever row or column its ridge lies on. The
// reference scans the pixels on every s-th row and column: on average 1/s^2
// of the ridge pixels too, but none at all of an axis-aligned ridge between
// its rows or columns. If none is found the threshold is halved down to 0.
// `row_flags` is a scratch buffer (resized to twice the width, reused across
// calls).
void FindAnchors(const GradientPlanes& planes,
                 int threshold,
                 int scan_interval,
                 std::vector<uint8_t>* row_flags,
                 std::vector<int32_t>* anchors);

// The drawing order of the anchors, most significant first: descending g,
// then descending sum of g over the 4 neighbours, then over the 4 diagonal
// ones (/32), then descending dx^2+dy^2, then ascending distance to the image
// centre; what is still tied keeps its input order (FindAnchors'). Every
// criterion is invariant under 90-degree rotations of the image about its
// centre, so the drawing order (which anchor starts a chain) is too.
//
// It is built in two steps, so that the detector ranks only the anchors that
// are still undrawn when their turn comes (most lie on an edge a stronger
// anchor has drawn by then): BucketAnchors groups them by g (one stable
// counting pass), RankBucket orders one group by the other criteria.

// Scratch buffers of the anchor order, reused across calls.
struct AnchorSortBuffers {
  struct Item {     // one anchor of a bucket while ranking it
    uint64_t rest;  // the criteria after g, packed, descending
    uint32_t index; // position in the bucket (input order)
    int32_t anchor;
  };
  struct Fine {  // one anchor of a group with equal g and rest
    uint64_t centre;
    uint32_t index;
    int32_t anchor;
  };
  std::vector<int32_t> staged;
  std::vector<uint32_t> bucket_end;  // per bucket of descending g: its end in the anchors
  std::vector<Item> items;
  std::vector<Fine> fine;
};

// Reorders interior anchors (as FindAnchors gives them) by descending g,
// stably, and sets buffers->bucket_end: bucket b (g = kAnchorBuckets-1-b)
// holds anchors [bucket_end[b-1], bucket_end[b]) (from 0 for b = 0).
constexpr int kAnchorBuckets = 2048;
void BucketAnchors(const GradientPlanes& planes, AnchorSortBuffers* buffers, std::vector<int32_t>* anchors);

// Orders anchors[0, n), all of one g and in input order, by the criteria
// after g (above).
void RankBucket(const GradientPlanes& planes, AnchorSortBuffers* buffers, int32_t* anchors, size_t n);

// The whole order at once: BucketAnchors, then RankBucket on every bucket.
void SortAnchors(const GradientPlanes& planes, AnchorSortBuffers* buffers, std::vector<int32_t>* anchors);

// The row of linear index p >= 0 in an image of width w: p / w by a double
// division, exact for p < 2^31 (a fractional quotient lies at least 1/w,
// relatively 1/p >= 2^-31, below the next integer, far more than its
// rounding error of 2^-53) and several times cheaper than idiv.
inline int RowOf(int32_t p, int w) {
  return static_cast<int>(static_cast<double>(p) / static_cast<double>(w));
}

// dx and dy at (x, y) in [0, width-1] x [0, height-1], bilinearly
// interpolated: with x0 = min(floor x, width-2) and fx = x - x0 (likewise in
// y), top = d[i] + fx (d[i+1] - d[i]) with the difference in integers, bottom
// the same one row down, and top + fy (bottom - top). Planes of at least 2x2;
// the caller guarantees the range. The AVX2 validation path forms the same
// values in the same order.
inline void GradientAt(const GradientPlanes& planes, double x, double y, double* gx, double* gy) {
  const int w = planes.width;
  const int x0 = std::min(static_cast<int>(x), w - 2);
  const int y0 = std::min(static_cast<int>(y), planes.height - 2);
  const double fx = x - x0, fy = y - y0;
  const size_t i = static_cast<size_t>(y0) * static_cast<size_t>(w) + static_cast<size_t>(x0);
  auto bilinear = [&](const std::vector<int16_t>& plane) {
    const double top = plane[i] + fx * (plane[i + 1] - plane[i]);
    const double bottom = plane[i + w] + fx * (plane[i + w + 1] - plane[i + w]);
    return top + fy * (bottom - top);
  };
  *gx = bilinear(planes.dx);
  *gy = bilinear(planes.dy);
}

// For each pixel (x[k], y[k]), k < n: projects it onto the line, clamps the
// projection to [0, width-1] x [0, height-1], interpolates dx and dy
// bilinearly there and writes |g . n| to abs_dot[k]. Returns how many pixels
// have a gradient g != 0 within the tolerance of the normal
// (|g x n| <= tan_tolerance |g . n|). Needs planes of at least 2x2. On CPUs
// with AVX2, four pixels at a time, bit for bit the values of the scalar path
// (the same IEEE operations in the same order, no fused multiply-add).
int ValidateOrientation(const GradientPlanes& planes,
                        const int32_t* x,
                        const int32_t* y,
                        int n,
                        const ValidationLine& line,
                        double* abs_dot);
// The portable scalar path of ValidateOrientation (tests compare the two).
int ValidateOrientationScalar(const GradientPlanes& planes,
                              const int32_t* x,
                              const int32_t* y,
                              int n,
                              const ValidationLine& line,
                              double* abs_dot);

}  // namespace lowvis::internal
