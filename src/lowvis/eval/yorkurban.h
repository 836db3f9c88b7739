// Reader for the York Urban Line Segment Database (Denis, Elder, Estrada, ECCV
// 2008) in the text export layout of the shared data folder:
//   DIR/P*/P*.jpg                       640x480 images
//   DIR/text_export/camera.txt          fx fy cx cy (0-based principal point)
//   DIR/text_export/<name>_lines.txt    x1 y1 x2 y2 vp (0-based pixels, vp 1..3)
//   DIR/text_export/<name>_vp.txt       3 VP rows, 1 std-error row, 3 orthogonalised rows
// '#' starts a comment in every text file. The reader handles any number of
// image folders (the public database has 102; the shared copy holds 51).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/lines/segment.h"

namespace lowvis {

// Pinhole intrinsics of the YorkUrban camera (0-based principal point).
struct YorkUrbanCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// A hand-labelled segment and the Manhattan direction it belongs to.
struct LabelledSegment {
  Segment segment;  // 0-based pixel endpoints; score is 0
  int vp = 0;       // 0..2: index into YorkUrbanImage::vp_directions
};

// One image of the database with its ground truth.
struct YorkUrbanImage {
  std::string name;        // folder name, e.g. "P1020177"
  std::string image_path;  // DIR/name/name.jpg
  std::vector<LabelledSegment> segments;
  // Unit VP directions in the camera frame (x right, y up, z forward), one per
  // column of the original `vp` matrix, in the order of the vp labels.
  std::array<cv::Vec3d, 3> vp_directions;
  // The orthogonalised directions (columns of `vp_orthogonal`), unit length.
  // Their order and sign may differ from vp_directions.
  std::array<cv::Vec3d, 3> vp_orthogonal;
  // Standard errors of the three VP estimates as given in the export.
  std::array<double, 3> vp_std_error{};
};

// A loaded database folder.
struct YorkUrbanDataset {
  std::string root;        // the folder that was loaded
  YorkUrbanCamera camera;  // shared by every image
  std::vector<YorkUrbanImage> images;  // sorted by name
};

// Loads every P* image folder of `dir` (sorted by name) with its text export.
// Throws IoError naming the missing file (camera.txt, an image's jpg, lines or
// vp file), or the path and line number of a corrupt entry (non-numeric or
// non-finite token, wrong column count, vp label outside 1..3, zero direction).
YorkUrbanDataset LoadYorkUrban(const std::string& dir);

// The segments of an image without their labels.
std::vector<Segment> GroundTruthSegments(const YorkUrbanImage& image);

// Homogeneous image point (u*w, v*w, w) of direction d under the dataset's
// convention u = cx + fx*dx/dz, v = cy - fy*dy/dz (camera y axis points up).
// w = dz, so a direction parallel to the image plane gives w = 0 (a point at
// infinity in image direction (dx, -dy)).
cv::Vec3d VpToImageHomogeneous(const cv::Vec3d& d, const YorkUrbanCamera& cam);

// The finite image point of direction d, or std::nullopt when
// |dz| <= 1e-12 * |d| (vanishing point at infinity).
std::optional<cv::Point2d> ProjectVp(const cv::Vec3d& d, const YorkUrbanCamera& cam);

// Undirected angle in degrees, in [0, 90], between a segment and the line from
// its midpoint to the homogeneous image point `vp_h` (which may be at
// infinity). 90 for a zero-length segment or a VP on the midpoint.
double SegmentVpAngleDeg(const Segment& segment, const cv::Vec3d& vp_h);

// Index (0..2) of the vertical VP: the direction with the largest |dy|.
int VerticalVpIndex(const std::array<cv::Vec3d, 3>& directions);

// The ground-truth horizon a*x + b*y + c = 0 (0-based pixels): the line through
// the projections of the two horizontal VPs of vp_directions (or of
// vp_orthogonal when `use_orthogonal`), normalised so a^2 + b^2 = 1 with b > 0
// (or a > 0 when b == 0). Returns (0, 0, 1), the line at infinity, when both
// horizontal VPs are at infinity or coincide.
cv::Vec3d GroundTruthHorizon(const YorkUrbanImage& image, const YorkUrbanCamera& cam,
                             bool use_orthogonal = false);

}  // namespace lowvis
