// Readers of place-recognition datasets. Each validates its files and names
// what is missing (IoError with the path).
//  - VPR-Bench layout: DIR/query/*, DIR/ref/* (images, sorted by name) and
//    DIR/ground_truth_new.csv ("query_index,ref ref ..." lines; "-1" = no
//    true match) or, without the CSV, VPR-Bench's ground_truth_new.npy.
//  - Same-file-name layout (e.g. Nordland): DIR/QUERY/* and DIR/REF/*; query
//    i matches the reference of the same file name and the references within
//    +-tolerance positions of it in the sorted reference list.
//  - VPR_Tutorial ground-truth matrices GThard / GTsoft: one row per
//    reference (database) image, one column per query, nonzero = same place;
//    a numeric .npy (e.g. unzipped from GT.npz) or a CSV of 0/1 rows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lowvis/eval/vpr_metrics.h"

namespace lowvis {

struct PlaceDataset {
  std::string root;
  std::vector<std::string> queries;     // image paths
  std::vector<std::string> references;  // image paths
  PlaceGroundTruth ground_truth;        // per query
};

// Image files (jpg, jpeg, png, ppm, pgm, bmp, tif, tiff) of DIR, sorted by name.
std::vector<std::string> ListImages(const std::string& dir);

PlaceDataset LoadVprBenchLayout(const std::string& dir);
PlaceDataset LoadSameNameLayout(const std::string& dir, const std::string& query_subdir,
                                const std::string& ref_subdir, int tolerance);

struct GroundTruthMatrix {
  int references = 0;
  int queries = 0;
  std::vector<uint8_t> values;  // references x queries, row-major
  bool at(int r, int q) const { return values[static_cast<size_t>(r) * queries + q] != 0; }
};

GroundTruthMatrix ReadGroundTruthMatrix(const std::string& path);

// For each query, the references marked in the matrix.
PlaceGroundTruth GroundTruthFromMatrix(const GroundTruthMatrix& hard);

// VPR_Tutorial's GTsoft rule: entries true in `soft` but not in `hard` are
// neither right nor wrong; their similarity is set to the minimum of S so
// they never count as decisions. std::invalid_argument on size mismatch.
void IgnoreSoftOnlyEntries(const GroundTruthMatrix& hard, const GroundTruthMatrix& soft, SimilarityMatrix* S);

}  // namespace lowvis
