#include "lowvis/geometry/rigid_transform.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "lowvis/core/error.h"
#include "lowvis/core/rng.h"

namespace lowvis {
namespace {

// A configuration whose second principal spread is below this share of the
// first (as a ratio of variances) is treated as collinear.
constexpr double kDegenerateRatio = 1e-10;
// Variances (m²) below this are treated as all points coincident.
constexpr double kDegenerateVariance = 1e-24;
constexpr double kPi = 3.14159265358979323846;

void CheckInputs(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  LOWVIS_CHECK_ARG(from.size() == to.size(),
                   "to",
                   "as many points as from (" + std::to_string(from.size()) + ")",
                   to.size());
  for (size_t i = 0; i < from.size(); ++i) {
    LOWVIS_CHECK_ARG(
        from[i].allFinite(), "from[" + std::to_string(i) + "]", "a finite point", from[i].transpose());
    LOWVIS_CHECK_ARG(to[i].allFinite(), "to[" + std::to_string(i) + "]", "a finite point", to[i].transpose());
  }
}

// True if the centred scatter matrix describes coincident or collinear points.
bool IsDegenerateScatter(const Eigen::Matrix3d& scatter) {
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter, Eigen::EigenvaluesOnly)
          .eigenvalues();  // ascending
  return eigenvalues(2) <= kDegenerateVariance || eigenvalues(1) <= kDegenerateRatio * eigenvalues(2);
}

// Kabsch over the pairs `indices` (size n >= 3).
template <typename Indices>
std::optional<Eigen::Isometry3d> FitIndices(const std::vector<Eigen::Vector3d>& from,
                                            const std::vector<Eigen::Vector3d>& to,
                                            const Indices& indices) {
  const size_t n = indices.size();
  if (n < 3) return std::nullopt;
  Eigen::Vector3d from_mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d to_mean = Eigen::Vector3d::Zero();
  for (const auto i : indices) {
    from_mean += from[i];
    to_mean += to[i];
  }
  from_mean /= static_cast<double>(n);
  to_mean /= static_cast<double>(n);

  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();  // Σ (from − mean)(to − mean)ᵀ
  Eigen::Matrix3d from_scatter = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d to_scatter = Eigen::Matrix3d::Zero();
  for (const auto i : indices) {
    const Eigen::Vector3d p = from[i] - from_mean;
    const Eigen::Vector3d q = to[i] - to_mean;
    cross.noalias() += p * q.transpose();
    from_scatter.noalias() += p * p.transpose();
    to_scatter.noalias() += q * q.transpose();
  }
  if (IsDegenerateScatter(from_scatter) || IsDegenerateScatter(to_scatter)) return std::nullopt;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();  // descending
  // Rank <= 1 cross-covariance: the rotation about some axis is undetermined.
  if (!(singular(1) > kDegenerateRatio * singular(0))) return std::nullopt;

  // R = V·diag(1, 1, ±1)·Uᵀ maximises tr(R·cross) with det R = +1.
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d rotation = svd.matrixV() * d * svd.matrixU().transpose();

  Eigen::Isometry3d to_from_from = Eigen::Isometry3d::Identity();
  to_from_from.linear() = rotation;
  to_from_from.translation() = to_mean - rotation * from_mean;
  return to_from_from;
}

// Flags the pairs with ‖T·from − to‖² < threshold²; returns their count.
int CollectInliers(const std::vector<Eigen::Vector3d>& from,
                   const std::vector<Eigen::Vector3d>& to,
                   const Eigen::Isometry3d& to_from_from,
                   double threshold_sq,
                   std::vector<uint8_t>* inliers) {
  const Eigen::Matrix3d rotation = to_from_from.linear();
  const Eigen::Vector3d translation = to_from_from.translation();
  int count = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    const bool inlier = (rotation * from[i] + translation - to[i]).squaredNorm() < threshold_sq;
    (*inliers)[i] = inlier ? 1 : 0;
    count += inlier ? 1 : 0;
  }
  return count;
}

std::vector<uint32_t> FlaggedIndices(const std::vector<uint8_t>& flags) {
  std::vector<uint32_t> indices;
  for (size_t i = 0; i < flags.size(); ++i) {
    if (flags[i]) indices.push_back(static_cast<uint32_t>(i));
  }
  return indices;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v(2), v(1), v(2), 0, -v(0), -v(1), v(0), 0;
  return m;
}

// Number of samples needed so that, with inlier ratio w, at least one 3-point
// sample is all-inlier with probability `confidence`.
int RequiredIterations(double inlier_ratio, double confidence, int max_iterations) {
  const double all_inlier = inlier_ratio * inlier_ratio * inlier_ratio;
  if (all_inlier >= 1.0) return 1;
  if (all_inlier <= 0.0) return max_iterations;
  const double needed = std::log(1.0 - confidence) / std::log(1.0 - all_inlier);
  if (!(needed < max_iterations)) return max_iterations;
  return std::max(1, static_cast<int>(std::ceil(needed)));
}

}  // namespace

std::optional<Eigen::Isometry3d> FitRigidTransform(const std::vector<Eigen::Vector3d>& from,
                                                   const std::vector<Eigen::Vector3d>& to) {
  CheckInputs(from, to);
  std::vector<uint32_t> all(from.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<uint32_t>(i);
  return FitIndices(from, to, all);
}

void RigidRansacOptions::Validate() const {
  LOWVIS_CHECK_ARG(std::isfinite(inlier_threshold_m) && inlier_threshold_m > 0,
                   "RigidRansacOptions::inlier_threshold_m",
                   "a finite value > 0",
                   inlier_threshold_m);
  LOWVIS_CHECK_ARG(max_iterations >= 1, "RigidRansacOptions::max_iterations", ">= 1", max_iterations);
  LOWVIS_CHECK_ARG(stop_inlier_ratio > 0 && stop_inlier_ratio <= 1,
                   "RigidRansacOptions::stop_inlier_ratio",
                   "a value in (0, 1]",
                   stop_inlier_ratio);
  LOWVIS_CHECK_ARG(min_inliers >= 3, "RigidRansacOptions::min_inliers", ">= 3", min_inliers);
  LOWVIS_CHECK_ARG(
      confidence > 0 && confidence < 1, "RigidRansacOptions::confidence", "a value in (0, 1)", confidence);
  LOWVIS_CHECK_ARG(std::isfinite(min_sigma_m) && min_sigma_m > 0,
                   "RigidRansacOptions::min_sigma_m",
                   "a finite value > 0",
                   min_sigma_m);
}

RigidRansacResult EstimateRigidTransformRansac(const std::vector<Eigen::Vector3d>& from,
                                               const std::vector<Eigen::Vector3d>& to,
                                               const RigidRansacOptions& options) {
  options.Validate();
  CheckInputs(from, to);
  RigidRansacResult result;
  const int n = static_cast<int>(from.size());
  result.inliers.assign(from.size(), 0);
  if (n < 3) return result;

  const double threshold_sq = options.inlier_threshold_m * options.inlier_threshold_m;
  Rng rng(options.seed);
  std::vector<uint8_t> flags(from.size(), 0);
  std::optional<Eigen::Isometry3d> best;
  int best_count = -1;
  int required = options.max_iterations;
  for (int iteration = 0; iteration < std::min(required, options.max_iterations); ++iteration) {
    std::array<int, 3> sample{};
    sample[0] = rng.UniformInt(0, n - 1);
    do {
      sample[1] = rng.UniformInt(0, n - 1);
    } while (sample[1] == sample[0]);
    do {
      sample[2] = rng.UniformInt(0, n - 1);
    } while (sample[2] == sample[0] || sample[2] == sample[1]);
    const std::optional<Eigen::Isometry3d> model = FitIndices(from, to, sample);
    if (!model) continue;
    const int count = CollectInliers(from, to, *model, threshold_sq, &flags);
    if (count <= best_count) continue;
    best_count = count;
    best = model;
    const double ratio = static_cast<double>(count) / n;
    if (ratio >= options.stop_inlier_ratio) break;
    required = RequiredIterations(ratio, options.confidence, options.max_iterations);
  }
  if (!best) return result;

  // Refit on the inliers, re-collect them with the refit and refit once more.
  Eigen::Isometry3d model = *best;
  CollectInliers(from, to, model, threshold_sq, &flags);
  if (const auto refit = FitIndices(from, to, FlaggedIndices(flags))) {
    model = *refit;
    std::vector<uint8_t> recollected(from.size(), 0);
    CollectInliers(from, to, model, threshold_sq, &recollected);
    if (const auto second = FitIndices(from, to, FlaggedIndices(recollected))) {
      model = *second;
      flags = std::move(recollected);
    }
  }

  // Residual statistics and the Gauss-Newton information of the final fit.
  const Eigen::Matrix3d rotation = model.linear();
  const Eigen::Vector3d translation = model.translation();
  double sum_sq = 0;
  int count = 0;
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();  // Σ JᵢᵀJᵢ
  for (int i = 0; i < n; ++i) {
    if (!flags[i]) continue;
    const Eigen::Vector3d rotated = rotation * from[i];
    sum_sq += (rotated + translation - to[i]).squaredNorm();
    ++count;
    Eigen::Matrix<double, 3, 6> jacobian;
    jacobian.leftCols<3>().setIdentity();
    jacobian.rightCols<3>() = -Skew(rotated);
    normal.noalias() += jacobian.transpose() * jacobian;
  }
  const double dof = 3.0 * count - 6.0;
  const double variance = std::max(options.min_sigma_m * options.min_sigma_m, dof > 0 ? sum_sq / dof : 0.0);

  result.to_from_from = model;
  result.inliers = std::move(flags);
  result.num_inliers = count;
  result.rmse_m = count > 0 ? std::sqrt(sum_sq / count) : 0.0;
  result.information = normal / variance;
  result.ok = count >= options.min_inliers;
  return result;
}

double RotationAngleDeg(const Eigen::Isometry3d& transform) {
  const Eigen::Quaterniond q(transform.linear());
  // 2·atan2(‖v‖, |w|) is accurate for small and large angles alike.
  const double angle = 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
  return angle * 180.0 / kPi;
}

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s) {
  const Eigen::Quaterniond qa(a.linear());
  Eigen::Quaterniond qb(b.linear());
  if (qa.dot(qb) < 0) qb.coeffs() = -qb.coeffs();  // shorter arc
  // qa · Exp(s · Log(qa⁻¹ qb)), valid for any s (extrapolation included).
  const Eigen::AngleAxisd relative(qa.conjugate() * qb);
  const Eigen::Quaterniond q =
      qa * Eigen::Quaterniond(Eigen::AngleAxisd(s * relative.angle(), relative.axis()));
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = q.normalized().toRotationMatrix();
  out.translation() = (1.0 - s) * a.translation() + s * b.translation();
  return out;
}

bool IsRigid(const Eigen::Isometry3d& transform, double tolerance) {
  if (!transform.matrix().allFinite()) return false;
  const Eigen::Matrix3d r = transform.linear();
  if (!((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tolerance)) return false;
  if (!(std::abs(r.determinant() - 1.0) <= tolerance)) return false;
  const Eigen::RowVector4d last_row = transform.matrix().row(3);
  return (last_row - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() <= tolerance;
}

}  // namespace lowvis
