#include "lowvis/eval/place_datasets.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "lowvis/core/error.h"

namespace lowvis {
namespace fs = std::filesystem;

std::vector<std::string> ListImages(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IoError(dir, "no such directory");
  static const std::set<std::string> kExt = {".jpg", ".jpeg", ".png", ".ppm", ".pgm", ".bmp", ".tif", ".tiff"};
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (e.is_regular_file() && kExt.count(ext)) files.push_back(e.path().string());
  }
  if (ec) throw IoError(dir, "cannot list directory: " + ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

PlaceDataset LoadVprBenchLayout(const std::string& dir) {
  PlaceDataset d;
  d.root = dir;
  d.queries = ListImages((fs::path(dir) / "query").string());
  d.references = ListImages((fs::path(dir) / "ref").string());
  const std::string gt = (fs::path(dir) / "ground_truth_new.csv").string();
  if (!fs::exists(gt)) throw IoError(gt, "missing ground truth (VPR-Bench layout: query/, ref/, ground_truth_new.csv)");
  d.ground_truth = ReadPlaceGroundTruthCsv(gt);
  if (d.ground_truth.size() != d.queries.size()) {
    throw IoError(gt, std::to_string(d.ground_truth.size()) + " ground-truth queries, but " +
                          std::to_string(d.queries.size()) + " images in " + (fs::path(dir) / "query").string());
  }
  for (const auto& refs : d.ground_truth) {
    for (int r : refs) {
      if (r >= static_cast<int>(d.references.size())) {
        throw IoError(gt, "reference index " + std::to_string(r) + " out of range (" +
                              std::to_string(d.references.size()) + " references)");
      }
    }
  }
  return d;
}

PlaceDataset LoadSameNameLayout(const std::string& dir, const std::string& query_subdir,
                                const std::string& ref_subdir, int tolerance) {
  LOWVIS_CHECK_ARG(tolerance >= 0, "tolerance", ">= 0", tolerance);
  PlaceDataset d;
  d.root = dir;
  d.queries = ListImages((fs::path(dir) / query_subdir).string());
  d.references = ListImages((fs::path(dir) / ref_subdir).string());
  std::map<std::string, int> ref_index;
  for (size_t i = 0; i < d.references.size(); ++i) ref_index[fs::path(d.references[i]).filename().string()] = static_cast<int>(i);
  d.ground_truth.resize(d.queries.size());
  for (size_t q = 0; q < d.queries.size(); ++q) {
    const auto it = ref_index.find(fs::path(d.queries[q]).filename().string());
    if (it == ref_index.end()) continue;  // no true reference: excluded from recall
    const int n = static_cast<int>(d.references.size());
    for (int r = std::max(0, it->second - tolerance); r <= std::min(n - 1, it->second + tolerance); ++r) {
      d.ground_truth[q].push_back(r);
    }
  }
  return d;
}

}  // namespace lowvis
