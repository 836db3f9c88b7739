// Absolute trajectory error (ATE) and relative pose error (RPE) exactly as the
// TUM RGB-D benchmark tools compute them (Sturm et al., IROS 2012;
// evaluate_ate.py and evaluate_rpe.py, ../shared/docs/SLAM_VPR.md §2.3-2.4).
//
// ATE: ground truth and estimate are associated by timestamp as associate.py
// does it, the estimate's positions are aligned to the ground truth's by the
// rigid (no scale) Horn/Kabsch fit of evaluate_ate.py's align(), and the
// per-pose distances are summarised.
//
// RPE: evaluate_rpe.py --fixed_delta --delta D --delta_unit U: for each
// estimated pose i the pose j whose index (time, path length, rotation or
// frame number) is closest to index_i + D, the last pose excluded as target;
// both poses are looked up in the ground truth by closest timestamp and the
// pair is dropped when either is further than twice the median ground-truth
// interval. The error is E = inv(inv(est_j)·est_i)·(inv(gt_j)·gt_i), with the
// tools' inv(T_j)·T_i ordering. When there are more than max_pairs pairs, a
// random subset of max_pairs is kept (std::mt19937_64 seeded with `seed`:
// deterministic, but not the same subset as Python's random.sample).
//
// Thread contract: pure functions of their arguments, reentrant.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "lowvis/eval/tum.h"

namespace lowvis {

struct AteOptions {
  double offset = 0;             // seconds added to the estimate's timestamps (--offset)
  double max_difference = 0.02;  // association window in seconds, strict (--max_difference)
  // Throws std::invalid_argument unless offset is finite and max_difference is
  // finite and >= 0.
  void Validate() const;
};

struct AteResult {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  size_t pairs = 0;  // associated (gt, estimate) pose pairs
  // Statistics of the per-pair errors in metres (NaN when pairs == 0): RMSE,
  // mean, median (mean of the two middle values for an even count), standard
  // deviation (population, numpy.std), min, max.
  double rmse = kNaN, mean = kNaN, median = kNaN, std = kNaN, min = kNaN, max = kNaN;
  // The rigid alignment: gt position ≈ gt_from_est · est position.
  Eigen::Isometry3d gt_from_est = Eigen::Isometry3d::Identity();
  std::vector<double> timestamps;             // estimate timestamps of the pairs, by gt time
  std::vector<double> gt_timestamps;          // ground-truth timestamps of the pairs
  std::vector<double> errors;                 // ‖gt_from_est · est_i − gt_i‖ in metres
  std::vector<Eigen::Vector3d> aligned_est;   // gt_from_est · est position
  std::vector<Eigen::Vector3d> gt_positions;  // ground-truth position
};

// The ATE of `estimate` against `groundtruth` (evaluate_ate.py). Inputs in any
// order (sorted internally; of equal timestamps the last one counts). Empty or
// non-overlapping inputs give pairs == 0 and NaN statistics.
AteResult ComputeAte(const Trajectory& groundtruth,
                     const Trajectory& estimate,
                     const AteOptions& options = {});

// The unit of RpeOptions::delta (evaluate_rpe.py --delta_unit s|m|rad|deg|f).
enum class RpeUnit { kSeconds, kMeters, kRadians, kDegrees, kFrames };

// "s", "m", "rad", "deg", "f".
std::string RpeUnitName(RpeUnit unit);
// Parses "s" | "m" | "rad" | "deg" | "f" (also "frames", "seconds", ...);
// std::invalid_argument otherwise.
RpeUnit ParseRpeUnit(const std::string& name);

struct RpeOptions {
  double delta = 1;                  // the pair distance in `unit` (--delta)
  RpeUnit unit = RpeUnit::kSeconds;  // what delta counts (--delta_unit)
  double offset = 0;                 // seconds added to the estimate's timestamps (--offset)
  size_t max_pairs = 10000;          // random subset above this many pairs (0 = all)
  uint64_t seed = 0;                 // seed of that subset
  // Throws std::invalid_argument unless delta is finite and > 0 and offset is
  // finite.
  void Validate() const;
};

struct RpeResult {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  size_t pairs = 0;  // evaluated (i, j) pairs
  // Translational errors ‖E_t‖ in metres and rotational errors
  // arccos((tr E_R − 1) / 2) in degrees (NaN when pairs == 0).
  double trans_rmse = kNaN, trans_mean = kNaN, trans_median = kNaN, trans_max = kNaN;
  double trans_std = kNaN, trans_min = kNaN;
  double rot_rmse_deg = kNaN, rot_mean_deg = kNaN, rot_median_deg = kNaN, rot_max_deg = kNaN;
  std::vector<double> timestamps;    // estimate timestamp of pose i of each pair, in time order
  std::vector<double> timestamps_j;  // estimate timestamp of pose j
  std::vector<double> trans_errors;  // metres
  std::vector<double> rot_errors_deg;
};

// The RPE of `estimate` against `groundtruth` (evaluate_rpe.py --fixed_delta).
// Inputs in any order (sorted internally; of equal timestamps the last one
// counts). Where evaluate_rpe.py raises ("number of overlap in the timestamps
// is too small"), pairs == 0; fewer than 2 pairs are returned as they are
// (the tool raises there too).
RpeResult ComputeRpe(const Trajectory& groundtruth,
                     const Trajectory& estimate,
                     const RpeOptions& options = {});

}  // namespace lowvis
