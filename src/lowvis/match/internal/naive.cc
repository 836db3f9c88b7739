#include "lowvis/match/internal/naive.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace lowvis::match_internal {

int NaiveHamming(const uchar* a, const uchar* b, int n) {
  int d = 0;
  for (int i = 0; i < n; ++i) {
    unsigned x = static_cast<unsigned>(a[i] ^ b[i]);
    while (x != 0) {
      d += static_cast<int>(x & 1u);
      x >>= 1;
    }
  }
  return d;
}

std::vector<std::vector<cv::DMatch>> NaiveKnnMatch(const cv::Mat& query, const cv::Mat& train,
                                                   int norm, int k) {
  std::vector<std::vector<cv::DMatch>> out(static_cast<size_t>(query.rows));
  if (train.rows == 0) return out;
  for (int q = 0; q < query.rows; ++q) {
    std::vector<std::pair<double, int>> all;
    for (int r = 0; r < train.rows; ++r) {
      double d = 0;
      if (norm == cv::NORM_HAMMING) {
        d = NaiveHamming(query.ptr<uchar>(q), train.ptr<uchar>(r), train.cols);
      } else {
        for (int c = 0; c < train.cols; ++c) {
          const double x = static_cast<double>(query.at<float>(q, c)) - train.at<float>(r, c);
          d += x * x;
        }
      }
      all.emplace_back(d, r);
    }
    std::stable_sort(all.begin(), all.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    const int keep = std::min(k, train.rows);
    for (int j = 0; j < keep; ++j) {
      const double d = norm == cv::NORM_HAMMING ? all[static_cast<size_t>(j)].first
                                                : std::sqrt(all[static_cast<size_t>(j)].first);
      out[static_cast<size_t>(q)].emplace_back(q, all[static_cast<size_t>(j)].second, 0,
                                               static_cast<float>(d));
    }
  }
  return out;
}

}  // namespace lowvis::match_internal
