// Line segment type shared by detectors, grouping and evaluation.
#pragma once

#include <cmath>
#include <vector>

namespace lowvis {

// A line segment from (x0, y0) to (x1, y1) in pixels, with pixel centres at
// integer coordinates (OpenCV's convention: the centre of the top-left pixel is
// (0, 0)), plus a detector-specific score (ELSED: salience; higher is better).
struct Segment {
  float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float score = 0;

  // Euclidean length in pixels.
  [[nodiscard]] float Length() const { return std::hypot(x1 - x0, y1 - y0); }
};

using Segments = std::vector<Segment>;

}  // namespace lowvis
