// Readers of place-recognition datasets. Each validates its files and names
// what is missing (IoError with the path).
//  - VPR-Bench layout: DIR/query/*, DIR/ref/* (images, sorted by name) and
//    DIR/ground_truth_new.csv ("query_index,ref ref ..." lines).
//  - Same-file-name layout (e.g. Nordland): DIR/QUERY/* and DIR/REF/*; query
//    i matches the reference of the same file name and the references within
//    +-tolerance positions of it in the sorted reference list.
#pragma once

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

}  // namespace lowvis
