#include "lowvis/match/internal/descriptors.h"

#include <cstddef>
#include <cstring>
#include <string>

#include "lowvis/core/error.h"
#include "lowvis/match/matcher.h"

namespace lowvis::match_internal {

AlignedWords::AlignedWords(size_t n) : size_(n) {
  const size_t count = n == 0 ? 1 : n;
  data_.reset(static_cast<uint64_t*>(::operator new[](count * sizeof(uint64_t), std::align_val_t{64})));
  std::memset(data_.get(), 0, count * sizeof(uint64_t));
}

void CheckDescriptors(const cv::Mat& m, const char* name, int norm) {
  if (m.empty()) return;
  const std::string arg = name;
  LOWVIS_CHECK_ARG(m.dims == 2, arg, "a 2-D descriptor matrix", std::to_string(m.dims) + " dimensions");
  if (norm == cv::NORM_HAMMING) {
    LOWVIS_CHECK_ARG(m.type() == CV_8UC1, arg, "CV_8UC1 descriptors for cv::NORM_HAMMING",
                     cv::typeToString(m.type()));
    LOWVIS_CHECK_ARG(m.cols <= kMaxHammingBytes, arg,
                     "at most " + std::to_string(kMaxHammingBytes) + " bytes per descriptor",
                     std::to_string(m.cols) + " columns");
  } else {
    LOWVIS_CHECK_ARG(m.type() == CV_32FC1, arg, "CV_32FC1 descriptors for cv::NORM_L2",
                     cv::typeToString(m.type()));
    LOWVIS_CHECK_ARG(m.cols <= kMaxL2Columns, arg,
                     "at most " + std::to_string(kMaxL2Columns) + " floats per descriptor",
                     std::to_string(m.cols) + " columns");
  }
  LOWVIS_CHECK_ARG(m.isContinuous(), arg, "a continuous matrix (clone() a column range)",
                   "a non-continuous " + std::to_string(m.rows) + "x" + std::to_string(m.cols) +
                       " matrix");
  LOWVIS_CHECK_ARG(m.rows <= kMaxDescriptorRows, arg,
                   "at most " + std::to_string(kMaxDescriptorRows) + " rows",
                   std::to_string(m.rows) + " rows");
}

void CheckPair(const cv::Mat& query, const cv::Mat& train, int norm) {
  LOWVIS_CHECK_ARG(norm == cv::NORM_HAMMING || norm == cv::NORM_L2, "norm",
                   "cv::NORM_HAMMING (" + std::to_string(cv::NORM_HAMMING) + ") or cv::NORM_L2 (" +
                       std::to_string(cv::NORM_L2) + ")",
                   norm);
  CheckDescriptors(query, "query", norm);
  CheckDescriptors(train, "train", norm);
  if (!query.empty() && !train.empty()) {
    LOWVIS_CHECK_ARG(query.cols == train.cols, "train",
                     std::to_string(query.cols) + " columns (as query)",
                     std::to_string(train.cols) + " columns");
  }
}

AlignedWords PackRows(const cv::Mat& m, int lanes, int rows_padded) {
  const int bytes = m.cols;
  const int words = WordsFor(bytes);
  const int64_t blocks = (static_cast<int64_t>(rows_padded) + lanes - 1) / lanes;
  AlignedWords out(static_cast<size_t>(blocks * words * lanes));
  uint64_t* dst = out.data();
  if (bytes % 8 == 0) {
    // Whole words (every shipped descriptor): fixed-size copies the compiler
    // turns into plain loads; the general loop below calls memcpy per word.
    for (int r = 0; r < m.rows; ++r) {
      const auto* src = m.ptr<uchar>(r);
      uint64_t* base = dst + (static_cast<int64_t>(r / lanes) * words) * lanes + r % lanes;
      for (int w = 0; w < words; ++w) {
        uint64_t v = 0;
        std::memcpy(&v, src + static_cast<ptrdiff_t>(8) * w, sizeof(v));
        base[static_cast<int64_t>(w) * lanes] = v;
      }
    }
    return out;
  }
  for (int r = 0; r < m.rows; ++r) {
    const uchar* src = m.ptr<uchar>(r);
    const int64_t base = (static_cast<int64_t>(r / lanes) * words) * lanes + r % lanes;
    for (int w = 0; w < words; ++w) {
      uint64_t v = 0;
      const int n = bytes - 8 * w < 8 ? bytes - 8 * w : 8;
      std::memcpy(&v, src + 8 * w, static_cast<size_t>(n));
      dst[base + static_cast<int64_t>(w) * lanes] = v;
    }
  }
  return out;
}

}  // namespace lowvis::match_internal
