// Image argument validation and loading at the library boundary.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace lowvis {

// Largest accepted side and pixel count (overflow-safe checks, DESIGN.md).
inline constexpr int64_t kMaxImageSide = int64_t{1} << 20;
inline constexpr int64_t kMaxImagePixels = int64_t{1} << 30;

// OpenCV type name such as "CV_8UC3".
std::string TypeName(int type);

// Throws std::invalid_argument unless width and height are in [0, kMaxImageSide]
// and width*height <= kMaxImagePixels. `argument` names the caller's argument.
void CheckImageSize(int64_t width, int64_t height, const std::string& argument);

// Checks `image` is CV_8UC1 of an accepted size (ROIs with a stride are fine).
void CheckGray8(const cv::Mat& image, const std::string& argument);

// Returns a CV_8UC1 view or conversion of `image`. Accepts CV_8UC1 (returned as
// is, no copy), CV_8UC3 (BGR) and CV_8UC4 (BGRA); anything else throws
// std::invalid_argument naming `argument`, the accepted types and the actual one.
cv::Mat ToGray8(const cv::Mat& image, const std::string& argument);

// Reads an image file with cv::imread `flags`. Throws IoError naming `path` if
// the file is missing or cannot be decoded. The size is checked after decoding.
cv::Mat ReadImage(const std::string& path, int flags = 1 /* cv::IMREAD_COLOR */);

}  // namespace lowvis
