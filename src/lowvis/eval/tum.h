// The TUM RGB-D benchmark layout (Sturm et al., IROS 2012;
// ../shared/docs/SLAM_VPR.md §2): rgb.txt / depth.txt file lists,
// groundtruth.txt trajectories, timestamp association exactly as the TUM
// tools' associate.py does it, the fr1/fr2/fr3 intrinsics, and frame loading
// (8-bit colour, 16-bit depth with 5000 = 1 m, 0 = no depth).
//
// Every reader accepts '#' comments, blank lines, CRLF line ends and space,
// comma or tab separators, and throws IoError naming the file (and line) for
// anything missing, unreadable or malformed.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "lowvis/geometry/camera.h"
#include "lowvis/geometry/stamped_pose.h"

namespace lowvis {

// StampedPose and Trajectory: lowvis/geometry/stamped_pose.h.

// Reads `timestamp tx ty tz qx qy qz qw` lines (Hamilton quaternion, scalar
// last). Lines with NaN values or a zero quaternion are skipped, as the TUM
// tools' read_trajectory does; quaternions are normalised. Sorted by time; of
// repeated timestamps the later line counts (the tools' dict). Extra columns
// are ignored. IoError naming "path:line" for fewer than 8 values or a
// non-number.
Trajectory ReadTumTrajectory(const std::string& path);
// The same lines, "%.6f" timestamps and 9 significant digits otherwise (read
// back bit-for-bit by ReadTumTrajectory up to that precision).
std::string FormatTumTrajectory(const Trajectory& trajectory);

// One row of rgb.txt / depth.txt.
struct TimedFile {
  double timestamp = 0;
  std::string path;  // as written in the list (relative to the sequence folder)
};
// The rows in file order; IoError naming "path:line" for a row without a file
// name or with a bad timestamp.
std::vector<TimedFile> ReadTumFileList(const std::string& path);

// associate.py: pairs (i, j) with |a[i] - (b[j] + offset)| < max_difference,
// taken greedily by smallest difference (ties: smaller a[i], then smaller
// b[j], as Python sorts the tuples), each index at most once; returned sorted
// by i. Inputs in any order. std::invalid_argument for a negative or
// non-finite max_difference or a non-finite offset.
std::vector<std::pair<size_t, size_t>> AssociateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double offset = 0,
                                                           double max_difference = 0.02);

// The TUM Kinect calibrations: "fr1", "fr2", "fr3" (fr3 is undistorted), or
// "ros" (525 / 525 / 319.5 / 239.5, no distortion); "freiburg1".."freiburg3"
// and any letter case are accepted too. std::invalid_argument for other names.
PinholeCamera TumCamera(const std::string& name);
// `camera` = "fr1" | "fr2" | "fr3" | "ros" | a file holding `fx fy cx cy [k1 k2
// p1 p2 k3]` ('#' comments allowed; IoError naming it when missing or
// malformed); "" = the folder's own camera.txt when it has one (as lowvis
// make-rgbd writes), else chosen from the folder name ("freiburg1"/"fr1" ..., the
// earliest match), else from the "# file: 'rgbd_dataset_freiburgN_...bag'"
// header of its rgb.txt, else fr1. The image size is 640x480.
PinholeCamera ResolveTumCamera(const std::string& camera, const std::string& sequence_dir);

// One associated RGB-D pair.
struct RgbdFrameFiles {
  double rgb_timestamp = 0;
  double depth_timestamp = 0;
  std::string rgb_path;  // absolute or relative to the working directory
  std::string depth_path;
};

struct RgbdSequence {
  std::string dir;
  PinholeCamera camera;
  std::vector<RgbdFrameFiles> frames;  // associated pairs, by rgb time
  Trajectory groundtruth;              // empty when groundtruth.txt is absent
};

// Opens a TUM sequence folder: rgb.txt, depth.txt (required), groundtruth.txt
// (optional), associated with max_difference. Files are checked when loaded.
RgbdSequence OpenTumSequence(const std::string& dir,
                             const std::string& camera = "",
                             double max_difference = 0.02);

// A loaded frame: colour (CV_8UC3 BGR) and depth in metres (CV_32FC1, 0 = no
// depth). IoError naming the file for a missing or unreadable image, a depth
// image that is not 16-bit single-channel, or a size mismatch.
struct RgbdImages {
  cv::Mat bgr;
  cv::Mat depth_m;
};
RgbdImages LoadTumFrame(const RgbdFrameFiles& frame, double depth_scale = 5000.0);

}  // namespace lowvis
