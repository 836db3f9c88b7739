#include "lowvis/slam/pose_refinement.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "lowvis/core/error.h"

namespace lowvis::slam {
namespace {

// Reprojection residual of a world point in normalised coordinates, scaled
// to units of sigma. Pose: angle-axis (3) then translation (3), cam_from_world.
struct ReprojectionResidual {
  ReprojectionResidual(const Eigen::Vector3d& x, const cv::Point2d& n, double scale)
      : x_(x), n_(n), scale_(scale) {}
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const T x[3] = {T(x_.x()), T(x_.y()), T(x_.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(pose, x, p);
    for (int i = 0; i < 3; ++i) p[i] += pose[3 + i];
    if (p[2] <= T(1e-6)) {
      residual[0] = residual[1] = T(0);
      return true;
    }
    residual[0] = (p[0] / p[2] - T(n_.x)) * T(scale_);
    residual[1] = (p[1] / p[2] - T(n_.y)) * T(scale_);
    return true;
  }
  Eigen::Vector3d x_;
  cv::Point2d n_;
  double scale_;
};

// Depth residual: the point's depth in the camera against the measured one, in sigmas.
struct DepthResidual {
  DepthResidual(const Eigen::Vector3d& x, double z, double sigma) : x_(x), z_(z), sigma_(sigma) {}
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const T x[3] = {T(x_.x()), T(x_.y()), T(x_.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(pose, x, p);
    residual[0] = (p[2] + pose[5] - T(z_)) / T(sigma_);
    return true;
  }
  Eigen::Vector3d x_;
  double z_, sigma_;
};

}  // namespace

double KinectDepthSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

void RefinePoseRgbd(const std::vector<Eigen::Vector3d>& points,
                    const std::vector<cv::Point2f>& pixels,
                    const std::vector<double>& depths,
                    const PinholeCamera& camera,
                    double sigma_px,
                    Eigen::Isometry3d* cam_from_world) {
  LOWVIS_CHECK_ARG(pixels.size() == points.size() && depths.size() == points.size(),
                   "pixels/depths",
                   "one per point (" + std::to_string(points.size()) + ")",
                   std::to_string(pixels.size()) + "/" + std::to_string(depths.size()));
  LOWVIS_CHECK_ARG(sigma_px > 0, "sigma_px", "> 0", sigma_px);
  if (points.size() < 6) return;
  const std::vector<cv::Point2d> n = camera.Normalize(pixels);
  const Eigen::AngleAxisd aa(cam_from_world->linear());
  double pose[6];
  const Eigen::Vector3d r = aa.angle() * aa.axis();
  for (int i = 0; i < 3; ++i) {
    pose[i] = r[i];
    pose[3 + i] = cam_from_world->translation()[i];
  }
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss huber(2.0);
  const double scale = 0.5 * (camera.fx + camera.fy) / sigma_px;
  for (size_t i = 0; i < points.size(); ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 6>(
                                 new ReprojectionResidual(points[i], n[i], scale)),
                             &huber,
                             pose);
    if (depths[i] > 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DepthResidual, 1, 6>(
                                   new DepthResidual(points[i], depths[i], KinectDepthSigma(depths[i]))),
                               &huber,
                               pose);
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 10;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  const Eigen::Vector3d rv(pose[0], pose[1], pose[2]);
  Eigen::Isometry3d refined = Eigen::Isometry3d::Identity();
  if (rv.norm() > 0) refined.linear() = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
  refined.translation() = Eigen::Vector3d(pose[3], pose[4], pose[5]);
  if (refined.matrix().allFinite()) *cam_from_world = refined;
}

}  // namespace lowvis::slam
