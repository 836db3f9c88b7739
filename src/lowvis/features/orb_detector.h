// Our ORB-style keypoint detector (Rublee et al., ICCV 2011; ORB-SLAM's grid
// distribution for the grid variant), written from the papers.
//
// Per pyramid level L (level image = cv::resize of level L-1, INTER_LINEAR,
// size round(W / scale_factor^L) x round(H / scale_factor^L)):
//  1. FAST-9 (segment test on the 16-pixel Bresenham circle of radius 3)
//     inside the region at least `edge_threshold` pixels from the level
//     border, with 3x3 non-maximum suppression on the FAST score (the largest
//     minimum |circle - centre| over a 9-arc: a corner at every threshold
//     below it). Our own code (internal/fast.cc), not cv::FAST: a bright/dark
//     pre-test on pixels 1/5/9/13, then, with SSE2, the exact scores of 16
//     pixels at once (saturating differences, minima over 2/4/8/9-arcs);
//     scalar elsewhere (ready for a NEON port). Checked against a naive
//     segment test in keypoint_detector_test.cc.
//  2. Selection of the level's quota of features (see `grid`):
//     - default: keep the 2*quota best FAST scores, then the `quota` best
//       Harris responses (k = harris_k, 7x7 block, 3x3 Sobel gradients,
//       gradients normalised by 1/(4*7*255));
//     - grid (ORB-SLAM): cells of about grid_cell px; a cell without a corner at
//       fast_threshold is searched again at min_fast_threshold; a quadtree
//       splits the most populated node first until there are `quota` nodes and
//       keeps the best FAST score of each. Response = FAST score.
//  3. Orientation by intensity centroid over the disc of radius patch_size/2:
//     angle = atan2(m01, m10) in degrees, [0, 360), image coordinates (y down),
//     as OpenCV's ORB.
// Quotas: level L gets max_features * w_L / sum(w), w_L = scale_factor^(-e*L)
// with e = level_weight_exponent (1 = OpenCV/ORB-SLAM, proportional to the
// level side; 2 = proportional to the level area); a level that yields fewer
// passes its unused quota to the next level.
// Keypoints: pt = level pixel mapped to level 0 by the exact resize ratio
// ((x + 0.5) * W / w_L - 0.5), size = patch_size * scale_factor^L, octave = L,
// class_id = -1. Order: by level, then by decreasing response, then (y, x).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/features/keypoint_detector.h"

namespace lowvis {

struct OrbDetectorOptions {
  int max_features = 500;        // upper bound on the number of keypoints (>= 1)
  int levels = 8;                // pyramid levels (1..32)
  double scale_factor = 1.2;     // ratio between consecutive levels (1, 4]
  int fast_threshold = 20;       // FAST threshold (1..254); ORB-SLAM's iniThFAST
  int min_fast_threshold = 7;    // grid only: retry threshold for empty cells (1..fast_threshold)
  int edge_threshold = 31;       // keypoints are >= this many level pixels from the level border
                                 // (>= patch_size/2 + 1 so that the orientation disc fits)
  int patch_size = 31;           // orientation disc diameter; KeyPoint::size at level 0 (odd, 7..127)
  double harris_k = 0.04;        // Harris k (default ranking only)
  bool grid = false;             // ORB-SLAM grid/quadtree distribution instead of Harris ranking
  int grid_cell = 30;            // grid only: cell side in level pixels (>= 8)
  double level_weight_exponent = 1.0;  // quota weight exponent, see above (0..4)
};

// The defaults of "orb" (OpenCV ORB's parameters) and "orb-grid" (ORB-SLAM's:
// edge 16 = EDGE_THRESHOLD 19 - 3, thresholds 20/7, cells of 30 px).
OrbDetectorOptions OrbDefaultOptions(int max_features);
OrbDetectorOptions OrbGridOptions(int max_features);

class OrbDetector : public KeypointDetector {
 public:
  // Throws std::invalid_argument naming the first option out of range.
  explicit OrbDetector(const OrbDetectorOptions& options);
  std::string Name() const override { return options_.grid ? "orb-grid" : "orb"; }
  void Detect(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints) const override;
  const OrbDetectorOptions& options() const { return options_; }

 private:
  OrbDetectorOptions options_;
  std::vector<int> umax_;  // half-width of each row of the orientation disc
  std::vector<int16_t> disc_u_, disc_v_;  // SIMD weights of the disc (radius <= 15)
};

// Orientation of the disc of radius `radius` centred on integer pixel (x, y) of
// a CV_8UC1 image by intensity centroid, in degrees [0, 360), image axes. The
// disc must lie inside the image (checked; std::invalid_argument otherwise).
float IntensityCentroidAngle(const cv::Mat& gray, int x, int y, int radius);

}  // namespace lowvis
