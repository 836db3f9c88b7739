#include "lowvis/eval/trajectory_metrics.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {

// Sorted by time, of equal timestamps the last in input order (what the TUM
// tools' dict of lines keeps).
Trajectory Canonical(const Trajectory& in) {
  Trajectory t = in;
  std::stable_sort(t.begin(), t.end(), [](const StampedPose& a, const StampedPose& b) {
    return a.timestamp < b.timestamp;
  });
  Trajectory out;
  out.reserve(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    if (i + 1 < t.size() && t[i + 1].timestamp == t[i].timestamp) continue;
    out.push_back(t[i]);
  }
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double Rms(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

// numpy.std (ddof 0).
double StdDev(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size()));
}

double Max(const std::vector<double>& v) {
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : *std::max_element(v.begin(), v.end());
}

double Min(const std::vector<double>& v) {
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : *std::min_element(v.begin(), v.end());
}

// evaluate_rpe.py's find_closest_index: a binary search towards t that keeps
// the first visited element with the smallest |L[k] - t| (so ties resolve as
// the tool resolves them). L sorted ascending, not empty.
size_t FindClosestIndex(const std::vector<double>& list, double t) {
  size_t beginning = 0;
  size_t end = list.size();
  double difference = std::abs(list[0] - t);
  size_t best = 0;
  while (beginning < end) {
    const size_t middle = (end + beginning) / 2;
    if (std::abs(list[middle] - t) < difference) {
      difference = std::abs(list[middle] - t);
      best = middle;
    }
    if (t == list[middle]) return middle;
    if (list[middle] > t) {
      end = middle;
    } else {
      beginning = middle + 1;
    }
  }
  return best;
}

// compute_angle: the rotation angle of a transform in radians.
double RotationAngle(const Eigen::Isometry3d& t) {
  const double c = (t.linear().trace() - 1) / 2;
  return std::acos(std::min(1.0, std::max(-1.0, c)));
}

// ominus(a, b) = inv(a)·b.
Eigen::Isometry3d Ominus(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) { return a.inverse() * b; }

}  // namespace

void AteOptions::Validate() const {
  LOWVIS_CHECK_ARG(std::isfinite(offset), "AteOptions::offset", "a finite value", offset);
  LOWVIS_CHECK_ARG(std::isfinite(max_difference) && max_difference >= 0,
                   "AteOptions::max_difference",
                   "a finite value >= 0",
                   max_difference);
}

AteResult ComputeAte(const Trajectory& groundtruth, const Trajectory& estimate, const AteOptions& options) {
  options.Validate();
  const Trajectory gt = Canonical(groundtruth);
  const Trajectory est = Canonical(estimate);
  std::vector<double> gt_t(gt.size()), est_t(est.size());
  for (size_t i = 0; i < gt.size(); ++i) gt_t[i] = gt[i].timestamp;
  for (size_t i = 0; i < est.size(); ++i) est_t[i] = est[i].timestamp;
  // evaluate_ate.py: associate(first = gt, second = est, offset, max_difference).
  const std::vector<std::pair<size_t, size_t>> matches =
      AssociateTimestamps(gt_t, est_t, options.offset, options.max_difference);
  AteResult r;
  r.pairs = matches.size();
  if (matches.empty()) return r;

  const size_t n = matches.size();
  Eigen::Matrix3Xd model(3, n), data(3, n);  // model = estimate, data = gt
  for (size_t k = 0; k < n; ++k) {
    data.col(static_cast<Eigen::Index>(k)) = gt[matches[k].first].world_from_cam.translation();
    model.col(static_cast<Eigen::Index>(k)) = est[matches[k].second].world_from_cam.translation();
  }
  const Eigen::Vector3d model_mean = model.rowwise().mean();
  const Eigen::Vector3d data_mean = data.rowwise().mean();
  const Eigen::Matrix3Xd model_c = model.colwise() - model_mean;
  const Eigen::Matrix3Xd data_c = data.colwise() - data_mean;
  // W = sum of outer(model_c, data_c); SVD of W^T = U D Vh.
  const Eigen::Matrix3d w = model_c * data_c.transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(w.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d vh = svd.matrixV().transpose();
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (u.determinant() * vh.determinant() < 0) s(2, 2) = -1;
  const Eigen::Matrix3d rot = u * s * vh;
  const Eigen::Vector3d trans = data_mean - rot * model_mean;
  r.gt_from_est = Eigen::Isometry3d::Identity();
  r.gt_from_est.linear() = rot;
  r.gt_from_est.translation() = trans;

  r.timestamps.reserve(n);
  r.gt_timestamps.reserve(n);
  r.errors.reserve(n);
  r.aligned_est.reserve(n);
  r.gt_positions.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d aligned = rot * model.col(static_cast<Eigen::Index>(k)) + trans;
    const Eigen::Vector3d g = data.col(static_cast<Eigen::Index>(k));
    r.timestamps.push_back(est[matches[k].second].timestamp);
    r.gt_timestamps.push_back(gt[matches[k].first].timestamp);
    r.errors.push_back((aligned - g).norm());
    r.aligned_est.push_back(aligned);
    r.gt_positions.push_back(g);
  }
  r.rmse = Rms(r.errors);
  r.mean = Mean(r.errors);
  r.median = Median(r.errors);
  r.std = StdDev(r.errors);
  r.min = Min(r.errors);
  r.max = Max(r.errors);
  return r;
}

std::string RpeUnitName(RpeUnit unit) {
  switch (unit) {
    case RpeUnit::kSeconds:
      return "s";
    case RpeUnit::kMeters:
      return "m";
    case RpeUnit::kRadians:
      return "rad";
    case RpeUnit::kDegrees:
      return "deg";
    case RpeUnit::kFrames:
      return "f";
  }
  return "?";
}

RpeUnit ParseRpeUnit(const std::string& name) {
  if (name == "s" || name == "seconds") return RpeUnit::kSeconds;
  if (name == "m" || name == "meters" || name == "metres") return RpeUnit::kMeters;
  if (name == "rad" || name == "radians") return RpeUnit::kRadians;
  if (name == "deg" || name == "degrees") return RpeUnit::kDegrees;
  if (name == "f" || name == "frames") return RpeUnit::kFrames;
  ThrowBadArgument("RPE delta unit", "s, m, rad, deg or f", "'" + name + "'");
}

void RpeOptions::Validate() const {
  LOWVIS_CHECK_ARG(std::isfinite(delta) && delta > 0, "RpeOptions::delta", "a finite value > 0", delta);
  LOWVIS_CHECK_ARG(std::isfinite(offset), "RpeOptions::offset", "a finite value", offset);
  const int u = static_cast<int>(unit);
  LOWVIS_CHECK_ARG(u >= 0 && u <= static_cast<int>(RpeUnit::kFrames), "RpeOptions::unit", "an RpeUnit", u);
}

RpeResult ComputeRpe(const Trajectory& groundtruth, const Trajectory& estimate, const RpeOptions& options) {
  options.Validate();
  RpeResult r;
  const Trajectory gt = Canonical(groundtruth);
  const Trajectory est = Canonical(estimate);
  if (gt.size() < 2 || est.size() < 2) return r;
  const double offset = options.offset;
  std::vector<double> stamps_gt(gt.size()), stamps_est(est.size());
  for (size_t i = 0; i < gt.size(); ++i) stamps_gt[i] = gt[i].timestamp;
  for (size_t i = 0; i < est.size(); ++i) stamps_est[i] = est[i].timestamp;

  // The tool's overlap check: estimate stamps reached back from their closest
  // gt stamps; fewer than 2 distinct ones and it raises.
  {
    std::vector<double> returned;
    for (double t_est : stamps_est) {
      const double t_gt = stamps_gt[FindClosestIndex(stamps_gt, t_est + offset)];
      const double t_back = stamps_est[FindClosestIndex(stamps_est, t_gt - offset)];
      if (std::find(returned.begin(), returned.end(), t_back) == returned.end()) returned.push_back(t_back);
      if (returned.size() >= 2) break;
    }
    if (returned.size() < 2) return r;
  }

  // The index each delta is measured in.
  const size_t n = est.size();
  std::vector<double> index(n);
  switch (options.unit) {
    case RpeUnit::kSeconds:
      index = stamps_est;
      break;
    case RpeUnit::kFrames:
      for (size_t i = 0; i < n; ++i) index[i] = static_cast<double>(i);
      break;
    case RpeUnit::kMeters:
    case RpeUnit::kRadians:
    case RpeUnit::kDegrees: {
      // distances_along_trajectory / rotations_along_trajectory over the
      // motions inv(T_{i+1})·T_i.
      const double scale = options.unit == RpeUnit::kDegrees ? 180.0 / M_PI : 1.0;
      double sum = 0;
      index[0] = 0;
      for (size_t i = 0; i + 1 < n; ++i) {
        const Eigen::Isometry3d motion = Ominus(est[i + 1].world_from_cam, est[i].world_from_cam);
        sum += options.unit == RpeUnit::kMeters ? motion.translation().norm() : RotationAngle(motion) * scale;
        index[i + 1] = sum;
      }
      break;
    }
  }

  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < n; ++i) {
    const size_t j = FindClosestIndex(index, index[i] + options.delta);
    if (j != n - 1) pairs.emplace_back(i, j);
  }
  if (options.max_pairs != 0 && pairs.size() > options.max_pairs) {
    // A uniform random subset (partial Fisher-Yates), kept in time order.
    std::mt19937_64 rng(options.seed);
    for (size_t k = 0; k < options.max_pairs; ++k) {
      std::uniform_int_distribution<size_t> pick(k, pairs.size() - 1);
      std::swap(pairs[k], pairs[pick(rng)]);
    }
    pairs.resize(options.max_pairs);
    std::sort(pairs.begin(), pairs.end());
  }

  std::vector<double> intervals(gt.size() - 1);
  for (size_t k = 0; k + 1 < gt.size(); ++k) intervals[k] = stamps_gt[k + 1] - stamps_gt[k];
  const double gt_max_time_difference = 2 * Median(intervals);

  for (const auto& [i, j] : pairs) {
    const double stamp_est_0 = stamps_est[i];
    const double stamp_est_1 = stamps_est[j];
    const size_t g0 = FindClosestIndex(stamps_gt, stamp_est_0 + offset);
    const size_t g1 = FindClosestIndex(stamps_gt, stamp_est_1 + offset);
    if (std::abs(stamps_gt[g0] - (stamp_est_0 + offset)) > gt_max_time_difference ||
        std::abs(stamps_gt[g1] - (stamp_est_1 + offset)) > gt_max_time_difference) {
      continue;
    }
    // error44 = ominus(ominus(est_1, est_0), ominus(gt_1, gt_0)).
    const Eigen::Isometry3d rel_est = Ominus(est[j].world_from_cam, est[i].world_from_cam);
    const Eigen::Isometry3d rel_gt = Ominus(gt[g1].world_from_cam, gt[g0].world_from_cam);
    const Eigen::Isometry3d error = Ominus(rel_est, rel_gt);
    r.timestamps.push_back(stamp_est_0);
    r.timestamps_j.push_back(stamp_est_1);
    r.trans_errors.push_back(error.translation().norm());
    r.rot_errors_deg.push_back(RotationAngle(error) * 180.0 / M_PI);
  }
  r.pairs = r.trans_errors.size();
  if (r.pairs == 0) return r;
  r.trans_rmse = Rms(r.trans_errors);
  r.trans_mean = Mean(r.trans_errors);
  r.trans_median = Median(r.trans_errors);
  r.trans_std = StdDev(r.trans_errors);
  r.trans_min = Min(r.trans_errors);
  r.trans_max = Max(r.trans_errors);
  r.rot_rmse_deg = Rms(r.rot_errors_deg);
  r.rot_mean_deg = Mean(r.rot_errors_deg);
  r.rot_median_deg = Median(r.rot_errors_deg);
  r.rot_max_deg = Max(r.rot_errors_deg);
  return r;
}

}  // namespace lowvis
