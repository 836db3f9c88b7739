// FAST-9 segment test (Rosten & Drummond 2006) for the ORB-style detectors.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis::internal {

struct FastCorner {
  int x = 0, y = 0;  // pixel in the image
  int score = 0;     // max over 9-arcs of the smallest |difference|: a corner at every t < score
};

// Appends to *corners (raster order) every FAST-9 corner at `threshold`
// (1..254) whose pixel lies in `rect`, and writes its score into *score_map
// (CV_8UC1 of the image size, caller-cleared). `rect` must be at least 3
// pixels inside `gray` (CV_8UC1); it is clipped to that region.
void DetectFast9(const cv::Mat& gray, cv::Rect rect, int threshold, cv::Mat* score_map,
                 std::vector<FastCorner>* corners);

// Keeps the corners of [begin, end) of *corners that survive 3x3 non-maximum
// suppression on score_map (strictly greater than the neighbours before it in
// raster order, greater or equal to those after), compacting them in place
// from `begin`; returns the new end.
size_t SuppressNonMax(const cv::Mat& score_map, std::vector<FastCorner>* corners, size_t begin,
                      size_t end);

// The FAST score of pixel p (see FastCorner::score; <= 0 when it is no corner); `offsets` are the 16 circle offsets for the image stride.
int Fast9Score(const uint8_t* p, const int offsets[16]);

// The 16 circle offsets (clockwise from the top) for row stride `step`.
void Fast9Offsets(size_t step, int offsets[16]);

}  // namespace lowvis::internal
