#include "lowvis/eval/matching_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "lowvis/core/error.h"
#include "lowvis/core/rng.h"
#include "lowvis/geometry/homography.h"

namespace lowvis {
namespace {

bool Inside(const cv::Point2d& p, cv::Size size) {
  return p.x >= -0.5 && p.y >= -0.5 && p.x < size.width - 0.5 && p.y < size.height - 0.5;
}

cv::Point2d Pt(const cv::KeyPoint& k) { return {k.pt.x, k.pt.y}; }

}  // namespace

std::vector<double> MatchReprojectionErrors(const std::vector<cv::KeyPoint>& kps1,
                                            const std::vector<cv::KeyPoint>& kps2,
                                            const std::vector<cv::DMatch>& matches,
                                            const cv::Matx33d& H) {
  std::vector<double> errors;
  errors.reserve(matches.size());
  for (const cv::DMatch& m : matches) {
    LOWVIS_CHECK_ARG(m.queryIdx >= 0 && m.queryIdx < static_cast<int>(kps1.size()), "matches.queryIdx",
                     "in [0, " + std::to_string(kps1.size()) + ")", m.queryIdx);
    LOWVIS_CHECK_ARG(m.trainIdx >= 0 && m.trainIdx < static_cast<int>(kps2.size()), "matches.trainIdx",
                     "in [0, " + std::to_string(kps2.size()) + ")", m.trainIdx);
    const cv::Point2d p = ApplyHomography(H, Pt(kps1[m.queryIdx]));
    const cv::Point2d q = Pt(kps2[m.trainIdx]);
    const double e = std::hypot(p.x - q.x, p.y - q.y);
    errors.push_back(std::isfinite(e) ? e : std::numeric_limits<double>::infinity());
  }
  return errors;
}

int CountCovisible(const std::vector<cv::KeyPoint>& kps1, cv::Size size1,
                   const std::vector<cv::KeyPoint>& kps2, cv::Size size2, const cv::Matx33d& H) {
  const cv::Matx33d Hinv = H.inv();
  int n1 = 0, n2 = 0;
  for (const cv::KeyPoint& k : kps1) n1 += Inside(ApplyHomography(H, Pt(k)), size2) ? 1 : 0;
  for (const cv::KeyPoint& k : kps2) n2 += Inside(ApplyHomography(Hinv, Pt(k)), size1) ? 1 : 0;
  return std::min(n1, n2);
}

int CountCorrespondences(const std::vector<cv::KeyPoint>& kps1, const std::vector<cv::KeyPoint>& kps2,
                         const cv::Matx33d& H, double radius_px) {
  LOWVIS_CHECK_ARG(radius_px > 0, "radius_px", "> 0", radius_px);
  if (kps1.empty() || kps2.empty()) return 0;
  // Bucket image-2 keypoints on a grid of cell size radius for an O(n) search.
  float min_x = kps2[0].pt.x, min_y = kps2[0].pt.y, max_x = min_x, max_y = min_y;
  for (const cv::KeyPoint& k : kps2) {
    min_x = std::min(min_x, k.pt.x);
    min_y = std::min(min_y, k.pt.y);
    max_x = std::max(max_x, k.pt.x);
    max_y = std::max(max_y, k.pt.y);
  }
  const double cell = radius_px;
  const int gw = static_cast<int>((max_x - min_x) / cell) + 1;
  const int gh = static_cast<int>((max_y - min_y) / cell) + 1;
  std::vector<int> start(static_cast<size_t>(gw) * gh + 1, 0), order(kps2.size());
  auto cell_of = [&](const cv::Point2f& p) {
    const int cx = std::min(gw - 1, static_cast<int>((p.x - min_x) / cell));
    const int cy = std::min(gh - 1, static_cast<int>((p.y - min_y) / cell));
    return cy * gw + cx;
  };
  for (const cv::KeyPoint& k : kps2) ++start[cell_of(k.pt) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (size_t i = 0; i < kps2.size(); ++i) order[fill[cell_of(kps2[i].pt)]++] = static_cast<int>(i);
  const double r2 = radius_px * radius_px;
  int count = 0;
  for (const cv::KeyPoint& k : kps1) {
    const cv::Point2d p = ApplyHomography(H, Pt(k));
    if (!std::isfinite(p.x) || p.x < min_x - cell || p.y < min_y - cell || p.x > max_x + cell ||
        p.y > max_y + cell) {
      continue;
    }
    const int cx = static_cast<int>(std::floor((p.x - min_x) / cell));
    const int cy = static_cast<int>(std::floor((p.y - min_y) / cell));
    bool found = false;
    for (int y = std::max(0, cy - 1); y <= std::min(gh - 1, cy + 1) && !found; ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(gw - 1, cx + 1) && !found; ++x) {
        const int c = y * gw + x;
        for (int j = start[c]; j < start[c + 1]; ++j) {
          const cv::Point2f& q = kps2[order[j]].pt;
          if ((q.x - p.x) * (q.x - p.x) + (q.y - p.y) * (q.y - p.y) < r2) {
            found = true;
            break;
          }
        }
      }
    }
    count += found ? 1 : 0;
  }
  return std::min(count, static_cast<int>(kps2.size()));
}

double RankedMatchAp(const std::vector<float>& distances, const std::vector<uint8_t>& correct,
                     int positives) {
  LOWVIS_CHECK_ARG(distances.size() == correct.size(), "correct.size()",
                   "distances.size() = " + std::to_string(distances.size()), correct.size());
  std::vector<int> order(distances.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return distances[a] < distances[b]; });
  const int total_correct = static_cast<int>(std::count_if(correct.begin(), correct.end(), [](uint8_t c) { return c != 0; }));
  if (total_correct == 0) return 0.0;
  const int denom = std::max(positives, total_correct);
  double sum = 0;
  int hits = 0;
  for (size_t r = 0; r < order.size(); ++r) {
    if (correct[order[r]] != 0) {
      ++hits;
      sum += static_cast<double>(hits) / static_cast<double>(r + 1);
    }
  }
  return sum / denom;
}

PairMatchingResult EvaluatePairMatches(const std::vector<cv::KeyPoint>& kps1, cv::Size size1,
                                       const std::vector<cv::KeyPoint>& kps2, cv::Size size2,
                                       const std::vector<cv::DMatch>& matches, const cv::Matx33d& H,
                                       const MatchingMetricOptions& options) {
  LOWVIS_CHECK_ARG(options.correct_px > 0, "correct_px", "> 0", options.correct_px);
  PairMatchingResult r;
  r.keypoints1 = static_cast<int>(kps1.size());
  r.keypoints2 = static_cast<int>(kps2.size());
  r.matches = static_cast<int>(matches.size());
  r.covisible = CountCovisible(kps1, size1, kps2, size2, H);
  r.correspondences = CountCorrespondences(kps1, kps2, H, options.correct_px);
  const std::vector<double> errors = MatchReprojectionErrors(kps1, kps2, matches, H);
  r.mma.assign(options.thresholds_px.size(), 0.0);
  for (size_t t = 0; t < options.thresholds_px.size(); ++t) {
    if (errors.empty()) break;
    const auto n = std::count_if(errors.begin(), errors.end(),
                                 [&](double e) { return e < options.thresholds_px[t]; });
    r.mma[t] = static_cast<double>(n) / static_cast<double>(errors.size());
  }
  std::vector<float> distances;
  std::vector<uint8_t> correct;
  for (size_t i = 0; i < matches.size(); ++i) {
    distances.push_back(matches[i].distance);
    correct.push_back(errors[i] < options.correct_px ? 1 : 0);
    r.correct += correct.back();
  }
  r.matching_score = r.covisible > 0 ? static_cast<double>(r.correct) / r.covisible : 0.0;
  r.ap = RankedMatchAp(distances, correct, r.correspondences);
  return r;
}

MatchingSummary SummarizeMatching(const std::vector<PairMatchingResult>& pairs,
                                  const MatchingMetricOptions& options) {
  MatchingSummary s;
  s.pairs = static_cast<int>(pairs.size());
  s.mma.assign(options.thresholds_px.size(), 0.0);
  s.homography_acc.assign(options.corner_thresholds_px.size(), 0.0);
  if (pairs.empty()) return s;
  for (const PairMatchingResult& p : pairs) {
    LOWVIS_CHECK_ARG(p.mma.size() == s.mma.size(), "pairs.mma.size()",
                     std::to_string(s.mma.size()) + " (options.thresholds_px)", p.mma.size());
    for (size_t t = 0; t < s.mma.size(); ++t) s.mma[t] += p.mma[t];
    for (size_t t = 0; t < s.homography_acc.size(); ++t) {
      s.homography_acc[t] += p.corner_error_px <= options.corner_thresholds_px[t] ? 1.0 : 0.0;
    }
    s.matching_score += p.matching_score;
    s.map += p.ap;
    s.inliers += p.inliers;
    s.matches += p.matches;
    s.correct += p.correct;
    s.keypoints += 0.5 * (p.keypoints1 + p.keypoints2);
    s.ms_per_image += 0.5 * p.ms;
  }
  const double n = static_cast<double>(pairs.size());
  for (double& v : s.mma) v /= n;
  for (double& v : s.homography_acc) v /= n;
  s.matching_score /= n;
  s.map /= n;
  s.inliers /= n;
  s.matches /= n;
  s.correct /= n;
  s.keypoints /= n;
  s.ms_per_image /= n;
  return s;
}

MarginInterval PairedBootstrapMargin(const std::vector<double>& a,
                                     const std::vector<double>& b,
                                     double confidence,
                                     int resamples,
                                     uint64_t seed) {
  LOWVIS_CHECK_ARG(a.size() == b.size(), "b.size()", std::to_string(a.size()) + " (a.size())", b.size());
  LOWVIS_CHECK_ARG(confidence > 0 && confidence < 1, "confidence", "a value in (0, 1)", confidence);
  LOWVIS_CHECK_ARG(resamples >= 1, "resamples", ">= 1", resamples);
  // A NaN would break the sort's ordering; every value must be a number.
  for (size_t i = 0; i < a.size(); ++i) {
    LOWVIS_CHECK_ARG(std::isfinite(a[i]), "a[" + std::to_string(i) + "]", "a finite value", a[i]);
    LOWVIS_CHECK_ARG(std::isfinite(b[i]), "b[" + std::to_string(i) + "]", "a finite value", b[i]);
  }
  MarginInterval m;
  m.pairs = static_cast<int>(a.size());
  if (a.empty()) {
    m.margin = m.lo = m.hi = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  const size_t n = a.size();
  std::vector<double> d(n);
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    d[i] = a[i] - b[i];
    sum += d[i];
  }
  m.margin = sum / static_cast<double>(n);
  Rng rng(seed);
  std::vector<double> means(static_cast<size_t>(resamples));
  for (double& mean : means) {
    double s = 0;
    for (size_t i = 0; i < n; ++i) s += d[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(n) - 1))];
    mean = s / static_cast<double>(n);
  }
  std::sort(means.begin(), means.end());
  // Nearest rank: the smallest value with at least a fraction q of the draws at or below it.
  auto quantile = [&](double q) {
    const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(resamples) - 1e-9));
    return means[std::clamp<size_t>(rank, 1, means.size()) - 1];
  };
  m.lo = quantile(0.5 * (1 - confidence));
  m.hi = quantile(0.5 * (1 + confidence));
  return m;
}

}  // namespace lowvis
