#include "lowvis/eval/vp_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "lowvis/core/error.h"

namespace lowvis {

double HorizonError(const cv::Vec3d& estimated, const cv::Vec3d& truth, cv::Size image_size) {
  LOWVIS_CHECK_ARG(image_size.width > 0 && image_size.height > 0, "image_size", "positive",
                   image_size);
  const double inf = std::numeric_limits<double>::infinity();
  auto y_at = [](const cv::Vec3d& l, double x) { return -(l[0] * x + l[2]) / l[1]; };
  for (const cv::Vec3d* l : {&estimated, &truth}) {
    if (!((*l)[1] != 0) || !std::isfinite((*l)[0] + (*l)[1] + (*l)[2])) return inf;
  }
  const double left = -0.5, right = image_size.width - 0.5;
  const double e = std::max(std::abs(y_at(estimated, left) - y_at(truth, left)),
                            std::abs(y_at(estimated, right) - y_at(truth, right)));
  return std::isfinite(e) ? e / image_size.height : inf;
}

void ErrorCdf(const std::vector<double>& errors, double max_error, std::vector<double>* x,
              std::vector<double>* y) {
  LOWVIS_CHECK_ARG(x != nullptr && y != nullptr, "x, y", "non-null", "nullptr");
  LOWVIS_CHECK_ARG(max_error > 0 && std::isfinite(max_error), "max_error", "> 0", max_error);
  x->clear();
  y->clear();
  std::vector<double> sorted;
  for (double e : errors) {
    if (std::isfinite(e)) sorted.push_back(std::max(0.0, e));
  }
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(errors.size());
  size_t k = 0;
  auto f = [&](size_t count) { return n > 0 ? count / n : 0.0; };
  while (k < sorted.size() && sorted[k] == 0) ++k;
  x->push_back(0);
  y->push_back(f(k));
  while (k < sorted.size() && sorted[k] <= max_error) {
    const double e = sorted[k];
    x->push_back(e);
    y->push_back(f(k));
    while (k < sorted.size() && sorted[k] == e) ++k;
    x->push_back(e);
    y->push_back(f(k));
  }
  x->push_back(max_error);
  y->push_back(f(k));
}

double ErrorAucPercent(const std::vector<double>& errors, double max_error) {
  LOWVIS_CHECK_ARG(max_error > 0 && std::isfinite(max_error), "max_error", "> 0", max_error);
  if (errors.empty()) return 0;
  double sum = 0;
  for (double e : errors) {
    if (std::isfinite(e)) sum += std::max(0.0, max_error - std::max(0.0, e));
  }
  return 100.0 * sum / (static_cast<double>(errors.size()) * max_error);
}

double UndirectedAngleDeg(const cv::Vec3d& a, const cv::Vec3d& b) {
  const double na = cv::norm(a), nb = cv::norm(b);
  if (!(na > 0) || !(nb > 0)) return 90.0;
  const double c = std::abs(a.dot(b));
  const double s = cv::norm(a.cross(b));
  return std::atan2(s, c) * 180.0 / CV_PI;
}

std::vector<double> AssignedDirectionErrorsDeg(const std::vector<cv::Vec3d>& truth,
                                               const std::vector<cv::Vec3d>& estimated) {
  LOWVIS_CHECK_ARG(truth.size() <= 8 && estimated.size() <= 8, "truth, estimated",
                   "at most 8 directions each", std::to_string(truth.size()) + ", " +
                                                    std::to_string(estimated.size()));
  const size_t nt = truth.size(), ne = estimated.size();
  // Permute the larger of the two index sets; pad estimates with "missing".
  const size_t n = std::max(nt, ne);
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::vector<double> best(nt, 90.0), current(nt);
  double best_sum = std::numeric_limits<double>::infinity();
  do {
    double sum = 0;
    for (size_t t = 0; t < nt; ++t) {
      const int e = perm[t];
      current[t] = e < static_cast<int>(ne) ? UndirectedAngleDeg(truth[t], estimated[e]) : 90.0;
      sum += current[t];
    }
    if (sum < best_sum) {
      best_sum = sum;
      best = current;
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  return best;
}

}  // namespace lowvis
