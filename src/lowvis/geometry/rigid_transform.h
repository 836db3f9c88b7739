// Rigid motions in 3-D: the least-squares fit of a rotation and translation to
// point correspondences (Kabsch / Umeyama without scale), its RANSAC wrapper
// with an information matrix from the inlier residuals, and the small SE(3)
// helpers the SLAM needs. All functions are pure and reentrant.
//
// Pose perturbation convention (shared with lowvis::slam::PoseGraph): a 6-vector
// [δt; δθ] perturbs T = (R, t) as t' = t + δt, R' = Exp(δθ)·R, translation
// first, rotation as a rotation vector in radians.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

namespace lowvis {

// The least-squares rigid motion with to[i] ≈ R·from[i] + t (Kabsch; Umeyama
// 1991 without scale; the reflection case is corrected, so det R = +1).
// std::nullopt for fewer than 3 pairs or a degenerate configuration (all points
// coincident or collinear in `from` or in `to`). Throws std::invalid_argument if
// the sizes differ or a point is not finite.
std::optional<Eigen::Isometry3d> FitRigidTransform(const std::vector<Eigen::Vector3d>& from,
                                                   const std::vector<Eigen::Vector3d>& to);

struct RigidRansacOptions {
  double inlier_threshold_m = 0.05;  // a pair is an inlier if ‖R·from + t − to‖ < this (metres)
  int max_iterations = 200;          // upper bound on minimal samples drawn
  double stop_inlier_ratio = 0.6;    // stop sampling once this share of pairs are inliers
  int min_inliers = 20;              // ok only with at least this many inliers after the refit
  double confidence = 0.999;         // adaptive stop: P(at least one all-inlier sample)
  double min_sigma_m = 0.001;        // floor of the residual σ behind `information` (metres)
  uint64_t seed = 1;                 // seed of the sampling RNG (deterministic)

  // Throws std::invalid_argument unless inlier_threshold_m > 0, max_iterations
  // >= 1, stop_inlier_ratio in (0, 1], min_inliers >= 3, confidence in (0, 1)
  // and min_sigma_m > 0, all finite.
  void Validate() const;
};

struct RigidRansacResult {
  bool ok = false;  // false: < 3 pairs, no non-degenerate sample, or < min_inliers
  // Maps `from` points onto `to` points (to ≈ to_from_from · from). Identity when
  // no model was found; the best model found otherwise (even when !ok).
  Eigen::Isometry3d to_from_from = Eigen::Isometry3d::Identity();
  std::vector<uint8_t> inliers;  // one flag per pair: the pairs the final model was fitted on
  int num_inliers = 0;
  double rmse_m = 0;  // RMS of ‖R·from + t − to‖ over the final inliers
  // Inverse covariance of the 6-D estimate of to_from_from in the perturbation
  // convention above (translation first, then rotation vector; metres, radians):
  //   Ω = Σ_i J_iᵀ J_i / σ²,  J_i = [I₃, −[R·from_i]×],
  //   σ² = max(min_sigma_m², Σ_i ‖r_i‖² / (3n − 6))  over the n final inliers,
  // i.e. the Gauss-Newton covariance of a least-squares fit with isotropic point
  // noise estimated from the residuals. Zero when no model was found. To use it
  // as a PoseGraphLink from node a to node b (from_T_to = a_from_b), pass the
  // points seen in b as `from` and the same points seen in a as `to`.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

// 3-point RANSAC over FitRigidTransform: minimal samples drawn with Rng(seed),
// scored by inlier count; the best model is refitted on its inliers, the
// inliers re-collected with the refitted model and the model refitted once
// more. The number of samples adapts to the inlier ratio (options.confidence).
// Throws std::invalid_argument for bad options, different sizes or non-finite
// points; fewer than 3 pairs gives ok == false.
RigidRansacResult EstimateRigidTransformRansac(const std::vector<Eigen::Vector3d>& from,
                                               const std::vector<Eigen::Vector3d>& to,
                                               const RigidRansacOptions& options = {});

// The rotation angle of a transform in degrees, in [0, 180].
double RotationAngleDeg(const Eigen::Isometry3d& transform);

// The pose between a (s = 0) and b (s = 1): translation interpolated linearly,
// rotation by quaternion slerp along the shorter arc. s outside [0, 1]
// extrapolates.
Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s);

// True if every entry is finite and the linear part is a rotation (RᵀR = I and
// det R = 1 within `tolerance`).
bool IsRigid(const Eigen::Isometry3d& transform, double tolerance = 1e-6);

}  // namespace lowvis
