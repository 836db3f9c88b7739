#include "lowvis/eval/data.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "lowvis/core/error.h"

#ifndef LOWVIS_DEFAULT_DATA_DIR
#error "LOWVIS_DEFAULT_DATA_DIR must be defined by the build"
#endif

namespace lowvis {
namespace {

namespace fs = std::filesystem;

std::string JoinNormal(const std::string& root, const std::string& name) {
  return (fs::path(root) / name).lexically_normal().string();
}

bool IsDirectory(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

}  // namespace

std::string DataRoot() {
  const char* env = std::getenv("LOWVIS_DATA");
  if (env != nullptr && env[0] != '\0') return env;
  return fs::path(LOWVIS_DEFAULT_DATA_DIR).lexically_normal().string();
}

std::optional<std::string> FindDataset(const std::string& name) {
  std::string path = JoinNormal(DataRoot(), name);
  if (IsDirectory(path)) return path;
  return std::nullopt;
}

std::string RequireDataset(const std::string& name, const std::string& root_override) {
  const std::string root = root_override.empty() ? DataRoot() : root_override;
  std::string path = JoinNormal(root, name);
  if (!IsDirectory(path)) {
    throw IoError(path, "dataset '" + name +
                            "' not found; set LOWVIS_DATA to the folder that holds the "
                            "datasets (now: '" + root + "')");
  }
  return path;
}

}  // namespace lowvis
