// Naive reference matchers for tests and benchmarks: every pair's distance
// byte by byte (Hamming) or in double (L2), then a stable sort by
// (distance, train index). Deliberately simple and slow; no input checks
// beyond those of the fast matchers' contract (same types and columns).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace lowvis::match_internal {

// Hamming distance of two byte strings of length n.
int NaiveHamming(const uchar* a, const uchar* b, int n);

// The k nearest train rows of every query row for cv::NORM_HAMMING (CV_8U)
// or cv::NORM_L2 (CV_32F; distances are sqrt of the double sum of squares,
// rounded to float), ascending by (distance, train index).
std::vector<std::vector<cv::DMatch>> NaiveKnnMatch(const cv::Mat& query, const cv::Mat& train,
                                                   int norm, int k);

}  // namespace lowvis::match_internal
