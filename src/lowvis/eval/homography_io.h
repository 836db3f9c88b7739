// Reading 3x3 ground-truth homographies (Oxford / HPatches text, OpenCV storage).
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace lowvis {

// Reads a 3x3 homography from `path`. Accepted formats:
//  - plain text with exactly 9 whitespace-separated numbers in row-major order
//    (Oxford "H1to3p", HPatches "H_1_2"; '#' starts a comment);
//  - cv::FileStorage XML, YAML or JSON (detected from the first non-blank
//    character '<', '%' or '{'); the first top-level matrix node is read.
// Throws IoError naming the path and the problem for a missing or unreadable
// file, a wrong count of numbers, a non-3x3 matrix, non-finite entries or a
// singular matrix (smallest/largest singular value <= 1e-13).
cv::Matx33d ReadHomography(const std::string& path);

}  // namespace lowvis
