#include "lowvis/geometry/rigid_transform.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "lowvis/core/rng.h"

namespace lowvis {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d MakePose(const Eigen::Vector3d& axis, double angle_deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle_deg * kPi / 180.0, axis.normalized()).toRotationMatrix();
  pose.translation() = t;
  return pose;
}

// Points in a box in front of a camera, as an RGB-D frame sees them.
std::vector<Eigen::Vector3d> RandomPoints(Rng& rng, int n) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    points.emplace_back(rng.Uniform(-1, 1), rng.Uniform(-0.8, 0.8), rng.Uniform(1, 3));
  }
  return points;
}

std::vector<Eigen::Vector3d> Apply(const Eigen::Isometry3d& t, const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : points) out.push_back(t * p);
  return out;
}

// [t_a − t_b; Log(R_a·R_bᵀ)]: the perturbation taking b to a (header's convention).
Eigen::Matrix<double, 6, 1> Delta(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::AngleAxisd rotation(Eigen::Matrix3d(a.linear() * b.linear().transpose()));
  Eigen::Matrix<double, 6, 1> delta;
  delta << a.translation() - b.translation(), rotation.angle() * rotation.axis();
  return delta;
}

TEST(FitRigidTransform, RecoversAKnownTransformExactly) {
  Rng rng(7);
  const auto from = RandomPoints(rng, 12);
  const Eigen::Isometry3d truth = MakePose({0.3, -1, 0.5}, 37, {0.4, -0.2, 1.1});
  const auto fit = FitRigidTransform(from, Apply(truth, from));
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT((fit->matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(FitRigidTransform, ThreePointsAndCoplanarPointsGiveAProperRotation) {
  // Coplanar points are where a naive SVD returns a reflection.
  const std::vector<Eigen::Vector3d> plane = {{0, 0, 2}, {1, 0, 2}, {0, 1, 2}, {1, 1, 2}, {0.5, 0.2, 2}};
  const Eigen::Isometry3d truth = MakePose({1, 1, 0}, 170, {0.1, 0.2, -0.3});
  for (size_t n : {size_t{3}, plane.size()}) {
    const std::vector<Eigen::Vector3d> from(plane.begin(), plane.begin() + static_cast<long>(n));
    const auto fit = FitRigidTransform(from, Apply(truth, from));
    ASSERT_TRUE(fit.has_value()) << n;
    EXPECT_NEAR(fit->linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((fit->matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-12) << n;
  }
}

TEST(FitRigidTransform, MatchesTheLeastSquaresOptimumOnNoisyData) {
  // The fit minimises Σ‖R·p + t − q‖²: no small perturbation may lower it.
  Rng rng(3);
  const auto from = RandomPoints(rng, 30);
  auto to = Apply(MakePose({0, 0, 1}, 20, {1, 0, 0}), from);
  for (auto& q : to) q += Eigen::Vector3d(rng.Normal(0, 0.02), rng.Normal(0, 0.02), rng.Normal(0, 0.02));
  const auto fit = FitRigidTransform(from, to);
  ASSERT_TRUE(fit.has_value());
  const auto cost = [&](const Eigen::Isometry3d& t) {
    double sum = 0;
    for (size_t i = 0; i < from.size(); ++i) sum += (t * from[i] - to[i]).squaredNorm();
    return sum;
  };
  const double best = cost(*fit);
  for (int k = 0; k < 6; ++k) {
    for (double step : {-1e-4, 1e-4}) {
      Eigen::Isometry3d moved = *fit;
      if (k < 3) {
        moved.translation()(k) += step;
      } else {
        moved.linear() =
            Eigen::AngleAxisd(step, Eigen::Vector3d::Unit(k - 3)).toRotationMatrix() * fit->linear();
      }
      EXPECT_GT(cost(moved), best) << k << " " << step;
    }
  }
}

TEST(FitRigidTransform, DegenerateInputsGiveNullopt) {
  const std::vector<Eigen::Vector3d> two = {{0, 0, 1}, {1, 0, 1}};
  EXPECT_FALSE(FitRigidTransform(two, two).has_value());
  EXPECT_FALSE(FitRigidTransform({}, {}).has_value());
  const std::vector<Eigen::Vector3d> collinear = {{0, 0, 1}, {1, 1, 2}, {2, 2, 3}, {-1, -1, 0}};
  EXPECT_FALSE(FitRigidTransform(collinear, collinear).has_value());
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(FitRigidTransform(same, same).has_value());
  // Non-degenerate `from` mapped onto collinear `to`.
  const std::vector<Eigen::Vector3d> triangle = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  EXPECT_FALSE(FitRigidTransform(triangle, collinear).has_value());
  EXPECT_FALSE(FitRigidTransform(collinear, triangle).has_value());
}

TEST(FitRigidTransform, BadArgumentsThrow) {
  const std::vector<Eigen::Vector3d> three = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  const std::vector<Eigen::Vector3d> two = {{0, 0, 1}, {1, 0, 1}};
  EXPECT_THROW(FitRigidTransform(three, two), std::invalid_argument);
  auto bad = three;
  bad[1].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(FitRigidTransform(three, bad), std::invalid_argument);
  EXPECT_THROW(EstimateRigidTransformRansac(bad, three), std::invalid_argument);
  try {
    FitRigidTransform(three, two);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("to: expected as many points as from (3), got 2"), std::string::npos)
        << e.what();
  }
}

TEST(RigidRansacOptions, ValidateRejectsBadValues) {
  EXPECT_NO_THROW(RigidRansacOptions{}.Validate());
  const auto expect_throw = [](auto mutate) {
    RigidRansacOptions o;
    mutate(o);
    EXPECT_THROW(o.Validate(), std::invalid_argument);
  };
  expect_throw([](RigidRansacOptions& o) { o.inlier_threshold_m = 0; });
  expect_throw([](RigidRansacOptions& o) { o.inlier_threshold_m = std::numeric_limits<double>::infinity(); });
  expect_throw([](RigidRansacOptions& o) { o.max_iterations = 0; });
  expect_throw([](RigidRansacOptions& o) { o.stop_inlier_ratio = 0; });
  expect_throw([](RigidRansacOptions& o) { o.stop_inlier_ratio = 1.5; });
  expect_throw([](RigidRansacOptions& o) { o.min_inliers = 2; });
  expect_throw([](RigidRansacOptions& o) { o.confidence = 1; });
  expect_throw([](RigidRansacOptions& o) { o.min_sigma_m = 0; });
  RigidRansacOptions bad;
  bad.min_inliers = 1;
  EXPECT_THROW(EstimateRigidTransformRansac({}, {}, bad), std::invalid_argument);
}

TEST(EstimateRigidTransformRansac, NoiselessDataIsRecoveredWithTheSigmaFloor) {
  Rng rng(11);
  const auto from = RandomPoints(rng, 40);
  const Eigen::Isometry3d truth = MakePose({1, 2, 3}, 25, {0.05, 0.3, -0.2});
  RigidRansacOptions options;
  options.min_sigma_m = 0.002;
  const RigidRansacResult r = EstimateRigidTransformRansac(from, Apply(truth, from), options);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.num_inliers, 40);
  EXPECT_LT((r.to_from_from.matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(r.rmse_m, 1e-9);
  // σ is floored at 2 mm, so the translation block is n/σ² · I (hand value).
  const Eigen::Matrix3d expected_tt = Eigen::Matrix3d::Identity() * 40 / (0.002 * 0.002);
  EXPECT_LT((r.information.topLeftCorner<3, 3>() - expected_tt).cwiseAbs().maxCoeff(),
            1e-6 * expected_tt(0, 0));
  EXPECT_TRUE(r.information.allFinite());
}

TEST(EstimateRigidTransformRansac, InformationIsTheGaussNewtonNormalMatrixOfTheResiduals) {
  // Independent of the closed form: a numerical Jacobian of the point
  // residuals under the perturbation t' = t + δt, R' = Exp(δθ)·R.
  Rng rng(5);
  const auto from = RandomPoints(rng, 25);
  auto to = Apply(MakePose({0, 1, 0.2}, -40, {0.2, 0, 0.5}), from);
  for (auto& q : to) q += Eigen::Vector3d(rng.Normal(0, 0.01), rng.Normal(0, 0.01), rng.Normal(0, 0.01));
  RigidRansacOptions options;
  options.inlier_threshold_m = 1.0;  // everything is an inlier
  const RigidRansacResult r = EstimateRigidTransformRansac(from, to, options);
  ASSERT_TRUE(r.ok);
  ASSERT_EQ(r.num_inliers, 25);
  const auto residuals = [&](const Eigen::Matrix<double, 6, 1>& d) {
    Eigen::Isometry3d t = r.to_from_from;
    t.translation() += d.head<3>();
    if (d.tail<3>().norm() > 0) {
      t.linear() = Eigen::AngleAxisd(d.tail<3>().norm(), d.tail<3>().normalized()).toRotationMatrix() *
                   r.to_from_from.linear();
    }
    Eigen::VectorXd res(3 * from.size());
    for (size_t i = 0; i < from.size(); ++i) res.segment<3>(3 * i) = t * from[i] - to[i];
    return res;
  };
  Eigen::MatrixXd jacobian(3 * from.size(), 6);
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d(k) = 1e-6;
    jacobian.col(k) = (residuals(d) - residuals(-d)) / 2e-6;
  }
  const double variance = residuals(Eigen::Matrix<double, 6, 1>::Zero()).squaredNorm() / (3 * 25 - 6);
  const Eigen::Matrix<double, 6, 6> expected = jacobian.transpose() * jacobian / variance;
  EXPECT_LT((r.information - expected).norm(), 1e-5 * expected.norm());
  EXPECT_NEAR(r.rmse_m * r.rmse_m * 25, residuals(Eigen::Matrix<double, 6, 1>::Zero()).squaredNorm(), 1e-12);
}

TEST(EstimateRigidTransformRansac, InformationMatchesAMonteCarloCovariance) {
  Rng rng(21);
  const auto from_true = RandomPoints(rng, 40);
  const Eigen::Isometry3d truth = MakePose({0.2, 1, -0.4}, 15, {0.3, -0.1, 0.2});
  const auto to_true = Apply(truth, from_true);
  RigidRansacOptions options;
  options.inlier_threshold_m = 0.2;
  const int trials = 3000;
  std::vector<Eigen::Matrix<double, 6, 1>> deltas;
  Eigen::Matrix<double, 6, 6> predicted = Eigen::Matrix<double, 6, 6>::Zero();  // mean of Ω⁻¹
  for (int k = 0; k < trials; ++k) {
    auto from = from_true;
    auto to = to_true;
    for (auto& p : from)
      p += Eigen::Vector3d(rng.Normal(0, 0.004), rng.Normal(0, 0.004), rng.Normal(0, 0.004));
    for (auto& q : to) q += Eigen::Vector3d(rng.Normal(0, 0.008), rng.Normal(0, 0.008), rng.Normal(0, 0.008));
    const RigidRansacResult r = EstimateRigidTransformRansac(from, to, options);
    ASSERT_TRUE(r.ok);
    ASSERT_EQ(r.num_inliers, 40);
    deltas.push_back(Delta(r.to_from_from, truth));
    predicted += r.information.inverse() / trials;
  }
  Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
  for (const auto& d : deltas) mean += d / trials;
  Eigen::Matrix<double, 6, 6> empirical = Eigen::Matrix<double, 6, 6>::Zero();
  for (const auto& d : deltas) empirical += (d - mean) * (d - mean).transpose() / (trials - 1);
  // Whitened by the prediction, the empirical covariance should be ≈ I.
  const Eigen::Matrix<double, 6, 6> l_inv = Eigen::Matrix<double, 6, 6>(predicted.llt().matrixL()).inverse();
  const Eigen::Matrix<double, 6, 6> whitened = l_inv * empirical * l_inv.transpose();
  const Eigen::Matrix<double, 6, 1> eig =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(whitened).eigenvalues();
  EXPECT_GT(eig.minCoeff(), 0.8) << eig.transpose();
  EXPECT_LT(eig.maxCoeff(), 1.25) << eig.transpose();
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(std::sqrt(empirical(i, i) / predicted(i, i)), 1.0, 0.1) << i;
  }
}

TEST(EstimateRigidTransformRansac, FindsTheModelWithHalfTheDataOutliers) {
  Rng rng(9);
  const int n = 200;
  const auto from = RandomPoints(rng, n);
  const Eigen::Isometry3d truth = MakePose({-1, 0.5, 2}, 60, {0.5, 0.5, -1});
  auto to = Apply(truth, from);
  std::vector<uint8_t> is_inlier(n, 1);
  for (int i = 0; i < n; ++i) {
    if (i % 2 == 1) {
      // Outliers: well away from their true position (> 0.3 m).
      Eigen::Vector3d offset(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
      to[i] += offset.normalized() * rng.Uniform(0.3, 2.0);
      is_inlier[i] = 0;
    } else {
      to[i] += Eigen::Vector3d(rng.Normal(0, 0.005), rng.Normal(0, 0.005), rng.Normal(0, 0.005));
    }
  }
  RigidRansacOptions options;
  options.inlier_threshold_m = 0.03;
  const RigidRansacResult r = EstimateRigidTransformRansac(from, to, options);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.inliers, is_inlier);
  EXPECT_EQ(r.num_inliers, n / 2);
  EXPECT_LT((r.to_from_from.translation() - truth.translation()).norm(), 0.005);
  EXPECT_LT(RotationAngleDeg(r.to_from_from.inverse() * truth), 0.3);
  // 3-D residual of N(0, 5 mm²·I) noise: RMS ≈ 5 mm · √3.
  EXPECT_NEAR(r.rmse_m, 0.005 * std::sqrt(3.0), 0.0015);

  // Same seed, same answer; another seed, the same inliers.
  const RigidRansacResult again = EstimateRigidTransformRansac(from, to, options);
  EXPECT_TRUE(again.to_from_from.isApprox(r.to_from_from, 0));
  options.seed = 99;
  EXPECT_EQ(EstimateRigidTransformRansac(from, to, options).inliers, is_inlier);
}

TEST(EstimateRigidTransformRansac, TooFewInliersIsNotOk) {
  Rng rng(4);
  const auto from = RandomPoints(rng, 10);
  const Eigen::Isometry3d truth = MakePose({0, 0, 1}, 10, {0.1, 0, 0});
  const RigidRansacResult r = EstimateRigidTransformRansac(from, Apply(truth, from));  // min_inliers 20
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.num_inliers, 10);
  EXPECT_LT((r.to_from_from.matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-9);

  const std::vector<Eigen::Vector3d> two = {{0, 0, 1}, {1, 0, 1}};
  const RigidRansacResult none = EstimateRigidTransformRansac(two, two);
  EXPECT_FALSE(none.ok);
  EXPECT_EQ(none.num_inliers, 0);
  EXPECT_EQ(none.inliers, std::vector<uint8_t>(2, 0));
  EXPECT_TRUE(none.to_from_from.isApprox(Eigen::Isometry3d::Identity()));

  const std::vector<Eigen::Vector3d> line = {{0, 0, 1}, {1, 0, 1}, {2, 0, 1}, {3, 0, 1}};
  EXPECT_FALSE(EstimateRigidTransformRansac(line, line).ok);
}

TEST(RotationAngleDeg, KnownAngles) {
  for (double angle : {0.0, 1e-4, 30.0, 90.0, 135.0, 179.0, 180.0}) {
    EXPECT_NEAR(RotationAngleDeg(MakePose({1, -2, 0.5}, angle, {1, 2, 3})), angle, 1e-9) << angle;
  }
  EXPECT_NEAR(RotationAngleDeg(MakePose({0, 0, 1}, -70, {0, 0, 0})), 70, 1e-9);
  EXPECT_NEAR(RotationAngleDeg(MakePose({0, 0, 1}, 350, {0, 0, 0})), 10, 1e-9);
}

TEST(Interpolate, EndpointsMidpointAndShorterArc) {
  const Eigen::Isometry3d a = MakePose({0, 0, 1}, 10, {0, 0, 0});
  const Eigen::Isometry3d b = MakePose({0, 0, 1}, 100, {2, -4, 6});
  EXPECT_TRUE(Interpolate(a, b, 0).isApprox(a, 1e-12));
  EXPECT_TRUE(Interpolate(a, b, 1).isApprox(b, 1e-12));
  EXPECT_TRUE(Interpolate(a, b, 0.5).isApprox(MakePose({0, 0, 1}, 55, {1, -2, 3}), 1e-12));
  EXPECT_TRUE(Interpolate(a, b, 2).isApprox(MakePose({0, 0, 1}, 190, {4, -8, 12}), 1e-12));
  // 170° → −170° (= 190°) goes through 180°, not through 0°.
  const Eigen::Isometry3d c = MakePose({1, 0, 0}, 170, {0, 0, 0});
  const Eigen::Isometry3d d = MakePose({1, 0, 0}, -170, {0, 0, 0});
  EXPECT_NEAR(RotationAngleDeg(Interpolate(c, d, 0.5)), 180, 1e-9);
  // A general axis: the half-way pose halves the relative rotation.
  const Eigen::Isometry3d e = MakePose({1, 2, 3}, 20, {0, 0, 0});
  const Eigen::Isometry3d f = e * MakePose({-3, 1, 1}, 80, {0, 0, 0});
  EXPECT_TRUE(Interpolate(e, f, 0.5).isApprox(e * MakePose({-3, 1, 1}, 40, {0, 0, 0}), 1e-12));
}

TEST(IsRigid, RotationsPassOthersFail) {
  EXPECT_TRUE(IsRigid(MakePose({1, 1, 1}, 33, {1, 2, 3})));
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 1.01;
  EXPECT_FALSE(IsRigid(scaled));
  Eigen::Isometry3d mirrored = Eigen::Isometry3d::Identity();
  mirrored.linear()(2, 2) = -1;
  EXPECT_FALSE(IsRigid(mirrored));
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(IsRigid(nan));
}

}  // namespace
}  // namespace lowvis
