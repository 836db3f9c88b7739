#include "lowvis/core/file.h"

#include <cctype>
#include <filesystem>
#include <fstream>

#include "lowvis/core/error.h"

namespace lowvis {

std::vector<uint8_t> ReadFileBytes(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw IoError(path, "cannot open " + what + " (no such file)");
  if (!std::filesystem::is_regular_file(path, ec)) throw IoError(path, "cannot open " + what + " (not a regular file)");
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(path, "cannot open " + what);
  const std::streamsize size = in.tellg();
  if (size < 0) throw IoError(path, "cannot read the size of " + what);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) throw IoError(path, "read error");
  return bytes;
}

bool IsImageFileName(const std::string& path) {
  static const char* const kExtensions[] = {".jpg", ".jpeg", ".png", ".ppm", ".pgm", ".bmp", ".tif", ".tiff"};
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* x : kExtensions) {
    if (e == x) return true;
  }
  return false;
}

}  // namespace lowvis
