// Helpers shared by the matchers: argument checks and word packing.
#pragma once

#include <cstdint>
#include <memory>
#include <new>

#include <opencv2/core.hpp>

namespace lowvis::match_internal {

// 64-byte aligned, zero-initialised array of 64-bit words.
class AlignedWords {
 public:
  AlignedWords() = default;
  explicit AlignedWords(size_t n);
  uint64_t* data() { return data_.get(); }
  const uint64_t* data() const { return data_.get(); }
  size_t size() const { return size_; }

 private:
  struct Free {
    void operator()(uint64_t* p) const { ::operator delete[](p, std::align_val_t{64}); }
  };
  std::unique_ptr<uint64_t[], Free> data_;
  size_t size_ = 0;
};

// Checks one descriptor matrix for `norm` (cv::NORM_HAMMING or cv::NORM_L2);
// an empty matrix always passes. Throws std::invalid_argument naming `name`.
void CheckDescriptors(const cv::Mat& m, const char* name, int norm);

// Checks norm, and that query and train agree in columns when both are non-empty.
void CheckPair(const cv::Mat& query, const cv::Mat& train, int norm);

// 64-bit words per row of a CV_8U matrix with `bytes` columns.
inline int WordsFor(int bytes) { return (bytes + 7) / 8; }

// Packs the rows of CV_8U `m` (continuous) into blocks of `lanes` rows (see
// PackedTrain in hamming_kernels.h); `rows_padded` >= m.rows rows are stored
// (rounded up to a multiple of lanes), the extra rows are zero.
AlignedWords PackRows(const cv::Mat& m, int lanes, int rows_padded);

}  // namespace lowvis::match_internal
