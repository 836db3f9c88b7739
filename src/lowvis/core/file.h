// File helpers: whole-file reading for the binary formats (place database,
// .npy) and the image file-name rule of directory listings.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lowvis {

// The bytes of a regular file. IoError naming the path ("cannot open
// <what>", not a regular file, read error).
std::vector<uint8_t> ReadFileBytes(const std::string& path, const std::string& what);

// True for the file names of the image formats lowvis reads from
// directories: .jpg .jpeg .png .ppm .pgm .bmp .tif .tiff (any case).
bool IsImageFileName(const std::string& path);

}  // namespace lowvis
