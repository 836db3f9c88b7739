// Synthetic test images: anti-aliased segments and polygons, noise, random
// homographies and warping. Pixel centres are at integer coordinates.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/core/rng.h"
#include "lowvis/lines/segment.h"

namespace lowvis {

// Draws `segs` onto a CV_8UC1 *image as bars of width `thickness_px` centred on
// each segment with butt ends at the endpoints, blending `value` by the area
// coverage of each pixel estimated from 4x4 sample points (the union of all
// bars, so crossings are not drawn twice). Zero-length segments are skipped.
void DrawSegments(cv::Mat* image, const std::vector<Segment>& segs, uint8_t value,
                  double thickness_px);

// A CV_8UC1 image of `background` with `segs` drawn in `foreground` (see
// DrawSegments): a horizontal segment at y = 10 is brightest on row 10.
cv::Mat RenderSegments(cv::Size size, const std::vector<Segment>& segs, uint8_t background,
                       uint8_t foreground, double thickness_px);

// Fills the polygons (vertices in pixel coordinates; a vertex at (10, 10) is
// the centre of pixel (10, 10), so an edge along x = 10 half-covers column 10)
// onto a CV_8UC1 *image with `value`, blended by area coverage from 4x4 sample
// points. Each polygon uses the even-odd rule; the result is their union.
void DrawPolygons(cv::Mat* image, const std::vector<std::vector<cv::Point2d>>& polygons,
                  uint8_t value);

// A CV_8UC1 image of `background` with one filled polygon in `foreground`.
cv::Mat RenderPolygon(cv::Size size, const std::vector<cv::Point2d>& polygon,
                      uint8_t background, uint8_t foreground);

// A CV_8UC1 image of `background` with axis-aligned rectangles (x, y, width,
// height in pixel coordinates, corners at (x, y) and (x+w, y+h)) in `foreground`.
cv::Mat RenderRectangles(cv::Size size, const std::vector<cv::Rect2d>& rects,
                         uint8_t background, uint8_t foreground);

// Adds i.i.d. N(0, sigma^2) noise to every element of a CV_8U (saturated and
// rounded) or CV_32F image, any channel count, drawing from `rng`.
void AddGaussianNoise(cv::Mat* image, double sigma, Rng& rng);

// A random homography of an image of `size` onto itself: a rotation about the
// centre by up to +-0.5*max_corner_shift_fraction rad, then each corner moved
// by up to max_corner_shift_fraction of the width (x) and height (y), through
// cv::getPerspectiveTransform. Draws are repeated until the corner quad stays
// convex with an area ratio in [0.5, 2]. Fraction must be in [0, 0.3].
cv::Matx33d RandomHomography(cv::Size size, Rng& rng, double max_corner_shift_fraction);

// Warps `image` by H (x_out ~ H x_in) into an image of size `out` with
// bilinear interpolation; outside pixels are 0 (BORDER_CONSTANT), or the
// nearest edge pixel when `replicate_border`.
cv::Mat WarpImage(const cv::Mat& image, const cv::Matx33d& H, cv::Size out,
                  bool replicate_border = false);

}  // namespace lowvis
