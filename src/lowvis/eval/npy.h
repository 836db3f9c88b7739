// Readers of NumPy .npy files (format versions 1-3), for ground truth that
// place-recognition datasets ship as numpy arrays. Every problem is an
// IoError naming the path.
//  - Numeric arrays: dtypes b1, u1/u2/u4/u8, i1/i2/i4/i8, f4, f8 (little-
//    endian or byte-order free), C or Fortran order; values are returned in
//    C (row-major) order as doubles. A VPR_Tutorial GT.npz is a zip of such
//    files (GThard.npy, GTsoft.npy): `unzip GT.npz` gives them.
//  - VPR-Bench's ground_truth_new.npy: an object array of rows
//    [query_index, [reference indices]] pickled by numpy (protocol 2). It is
//    read by a restricted unpickler that only knows the opcodes such a file
//    uses and only the globals numpy.core.multiarray._reconstruct,
//    numpy.ndarray and numpy.dtype; nothing is ever executed.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "lowvis/eval/vpr_metrics.h"

namespace lowvis {

struct NpyArray {
  std::vector<size_t> shape;
  std::vector<double> values;  // C order, product(shape) values
};

NpyArray ReadNpyNumeric(const std::string& path);

// Rows [query_index, [refs...]] with query indices 0..Q-1 each once; a row
// whose references are [-1] has no true match (an empty list).
PlaceGroundTruth ReadVprBenchGroundTruthNpy(const std::string& path);

}  // namespace lowvis
