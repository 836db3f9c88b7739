#include "lowvis/slam/pose_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "lowvis/core/rng.h"
#include "lowvis/geometry/rigid_transform.h"

namespace lowvis::slam {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Eigen::Isometry3d MakePose(const Eigen::Vector3d& axis, double angle_deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
  pose.translation() = t;
  return pose;
}

// The perturbation convention of PoseGraphLink::information: t' = t + δt, R' = Exp(δθ)·R.
Eigen::Isometry3d Perturb(const Eigen::Isometry3d& pose, const Vector6d& delta) {
  Eigen::Isometry3d out = pose;
  out.translation() += delta.head<3>();
  if (delta.tail<3>().norm() > 0) {
    out.linear() =
        Eigen::AngleAxisd(delta.tail<3>().norm(), delta.tail<3>().normalized()).toRotationMatrix() *
        pose.linear();
  }
  return out;
}

// The inverse of Perturb: δ with a = Perturb(b, δ).
Vector6d Delta(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::AngleAxisd rotation(Eigen::Matrix3d(a.linear() * b.linear().transpose()));
  Vector6d delta;
  delta << a.translation() - b.translation(), rotation.angle() * rotation.axis();
  return delta;
}

Matrix6d DiagonalInformation(double sigma_m, double sigma_deg) {
  Vector6d d;
  d << Eigen::Vector3d::Constant(1 / (sigma_m * sigma_m)),
      Eigen::Vector3d::Constant(1 / (sigma_deg * kDeg * sigma_deg * kDeg));
  return d.asDiagonal();
}

PoseGraphLink MakeLink(
    uint32_t from, uint32_t to, const Eigen::Isometry3d& from_T_to, const Matrix6d& info, bool seq) {
  PoseGraphLink link;
  link.from = from;
  link.to = to;
  link.from_T_to = from_T_to;
  link.information = info;
  link.sequential = seq;
  return link;
}

double MaxPositionError(const PoseGraph& graph, const std::vector<Eigen::Isometry3d>& truth) {
  double worst = 0;
  for (uint32_t i = 0; i < truth.size(); ++i) {
    worst = std::max(worst, (graph.Pose(i).translation() - truth[i].translation()).norm());
  }
  return worst;
}

// A square loop of 3 m sides walked by a camera, one node every 0.5 m (24
// nodes), with noisy odometry (σ 1 cm, 0.5°), dead-reckoned initial poses,
// correct loop links near the start, and optionally one loop link whose
// translation is 1 m off.
struct SquareLoop {
  std::vector<Eigen::Isometry3d> truth;
  std::vector<PoseGraphLink> links;
  std::vector<Eigen::Isometry3d> initial;
  size_t wrong_link = 0;  // index in `links` when added
};

SquareLoop MakeSquareLoop(bool with_wrong_link, uint64_t seed) {
  SquareLoop s;
  Rng rng(seed);
  const int per_side = 6;
  for (int side = 0; side < 4; ++side) {
    for (int k = 0; k < per_side; ++k) {
      const double along = 0.5 * k;
      Eigen::Vector3d p;
      switch (side) {
        case 0:
          p = {along, 0, 0};
          break;
        case 1:
          p = {3, along, 0};
          break;
        case 2:
          p = {3 - along, 3, 0};
          break;
        default:
          p = {0, 3 - along, 0};
          break;
      }
      // Heading along the side, with a small wobble of the camera.
      const Eigen::Isometry3d heading = MakePose({0, 0, 1}, 90.0 * side, p);
      s.truth.push_back(heading *
                        MakePose({1, 0.3, 0}, rng.Uniform(-5, 5), {0, 0, rng.Uniform(-0.05, 0.05)}));
    }
  }
  const int n = static_cast<int>(s.truth.size());
  const Matrix6d odometry_info = DiagonalInformation(0.01, 0.5);
  const Matrix6d loop_info = DiagonalInformation(0.02, 1.0);
  const auto noisy = [&](const Eigen::Isometry3d& t, double sigma_m, double sigma_deg) {
    Vector6d d;
    d << rng.Normal(0, sigma_m), rng.Normal(0, sigma_m), rng.Normal(0, sigma_m),
        rng.Normal(0, sigma_deg * kDeg), rng.Normal(0, sigma_deg * kDeg), rng.Normal(0, sigma_deg * kDeg);
    return Perturb(t, d);
  };
  const auto relative = [&](int a, int b) { return s.truth[a].inverse() * s.truth[b]; };
  for (int i = 0; i + 1 < n; ++i) {
    s.links.push_back(MakeLink(i, i + 1, noisy(relative(i, i + 1), 0.01, 0.5), odometry_info, true));
  }
  for (const auto& [a, b] :
       std::vector<std::pair<int, int>>{{n - 1, 0}, {n - 2, 0}, {n - 1, 1}, {n - 2, 1}}) {
    s.links.push_back(MakeLink(a, b, noisy(relative(a, b), 0.02, 1.0), loop_info, false));
  }
  if (with_wrong_link) {
    Eigen::Isometry3d wrong = relative(n - 4, 2);
    wrong.translation() += Eigen::Vector3d(0.6, -0.8, 0);  // 1 m off
    s.wrong_link = s.links.size();
    s.links.push_back(MakeLink(n - 4, 2, wrong, loop_info, false));
  }
  // Dead reckoning through the odometry links.
  s.initial.push_back(s.truth[0]);
  for (int i = 0; i + 1 < n; ++i) s.initial.push_back(s.initial.back() * s.links[i].from_T_to);
  return s;
}

PoseGraph BuildGraph(const SquareLoop& s, const PoseGraphOptions& options, int skip_link = -1) {
  PoseGraph graph(options);
  for (const auto& pose : s.initial) graph.AddNode(pose);
  for (size_t i = 0; i < s.links.size(); ++i) {
    if (static_cast<int>(i) != skip_link) graph.AddLink(s.links[i]);
  }
  return graph;
}

TEST(PoseGraph, RemovesTheWrongLoopLinkAndKeepsTheRightOnes) {
  const SquareLoop s = MakeSquareLoop(/*with_wrong_link=*/true, 1);
  PoseGraph graph = BuildGraph(s, {});
  const double dead_reckoning_error = MaxPositionError(graph, s.truth);
  int removed_at = -1;
  for (int call = 1; call <= 12; ++call) {
    const PoseGraphSummary summary = graph.Optimize();
    EXPECT_GE(summary.solves, 1);
    if (summary.links_removed > 0 && removed_at < 0) removed_at = call;
  }
  // k = 2, limit 64: seven consecutive calls above 0.3 m (scale 128).
  EXPECT_EQ(removed_at, 7);
  for (size_t i = 0; i < graph.Links().size(); ++i) {
    EXPECT_EQ(graph.Links()[i].active, i != s.wrong_link) << i;
    if (i != s.wrong_link) {
      EXPECT_EQ(graph.Links()[i].covariance_scale, 1.0) << i;
    }
  }
  EXPECT_EQ(graph.NumActiveLinks(), s.links.size() - 1);
  // Against the generated ground truth.
  // Against the generated ground truth: odometry noise over a 24-link loop
  // leaves ~0.1 m at the far side whatever the back end does, so the bound is
  // the optimum of the graph without the wrong link (same noise, no outlier).
  PoseGraphOptions plain;
  plain.adapt_covariances = false;
  PoseGraph oracle = BuildGraph(s, plain, static_cast<int>(s.wrong_link));
  oracle.Optimize();
  const double oracle_error = MaxPositionError(oracle, s.truth);
  const double error = MaxPositionError(graph, s.truth);
  EXPECT_LT(error, oracle_error + 0.002);
  EXPECT_LT(error, 0.15);
  EXPECT_LT(error, 0.5 * dead_reckoning_error);
  EXPECT_LT(error, dead_reckoning_error);

  // Without the adaptive rule the wrong link stays and bends the loop.
  PoseGraph fixed = BuildGraph(s, plain);
  fixed.Optimize();
  EXPECT_EQ(fixed.NumActiveLinks(), s.links.size());
  EXPECT_GT(MaxPositionError(fixed, s.truth), oracle_error + 0.1);
}

TEST(PoseGraph, AfterARemovalThePosesAreThoseOfTheGraphWithoutTheLink) {
  const SquareLoop s = MakeSquareLoop(true, 2);
  PoseGraphOptions options;
  options.max_rounds = 20;  // adapt to convergence within one call
  PoseGraph graph = BuildGraph(s, options);
  const PoseGraphSummary summary = graph.Optimize();
  EXPECT_EQ(summary.links_removed, 1);
  EXPECT_FALSE(graph.Links()[s.wrong_link].active);
  EXPECT_GE(summary.solves, 8);

  PoseGraphOptions plain;
  plain.adapt_covariances = false;
  plain.max_iterations = 100;
  PoseGraph reference = BuildGraph(s, plain, static_cast<int>(s.wrong_link));
  reference.Optimize();
  for (uint32_t i = 0; i < graph.NumNodes(); ++i) {
    EXPECT_LT((graph.Pose(i).translation() - reference.Pose(i).translation()).norm(), 1e-4) << i;
  }
  EXPECT_LT(MaxPositionError(graph, s.truth), MaxPositionError(reference, s.truth) + 1e-4);
}

TEST(PoseGraph, ABridgeIsNeverRemoved) {
  // Chain 0-1-2 of odometry links plus a second, conflicting odometry link
  // 1-2 that is 1 m off. Both share the error and grow together; once both pass
  // the limit one of them is removed and the other, now a bridge, stays.
  PoseGraph graph;
  const Matrix6d info = DiagonalInformation(0.01, 0.5);
  const Eigen::Isometry3d step = MakePose({0, 0, 1}, 10, {0.5, 0, 0});
  Eigen::Isometry3d wrong_step = step;
  wrong_step.translation().y() += 1.0;
  for (int i = 0; i < 3; ++i) graph.AddNode(Eigen::Isometry3d::Identity());
  graph.AddLink(MakeLink(0, 1, step, info, true));
  const size_t good = graph.AddLink(MakeLink(1, 2, step, info, true));
  const size_t bad = graph.AddLink(MakeLink(1, 2, wrong_step, info, true));
  EXPECT_TRUE(graph.IsBridge(0));
  EXPECT_FALSE(graph.IsBridge(good));
  EXPECT_FALSE(graph.IsBridge(bad));
  for (int call = 1; call <= 6; ++call) {
    const PoseGraphSummary summary = graph.Optimize();
    EXPECT_NEAR(graph.Links()[good].error_m, 0.5, 1e-4) << call;
    EXPECT_NEAR(graph.Links()[bad].error_m, 0.5, 1e-4) << call;
    EXPECT_EQ(graph.Links()[good].covariance_scale, std::pow(2.0, call));
    EXPECT_EQ(summary.links_removed, 0) << call;
  }
  const PoseGraphSummary seventh = graph.Optimize();  // both at 128 > 64
  EXPECT_EQ(seventh.links_removed, 1);
  EXPECT_EQ(seventh.solves, 2);  // re-solved without the removed link
  // Exactly one of the two goes; the survivor is a bridge.
  ASSERT_NE(graph.Links()[good].active, graph.Links()[bad].active);
  const size_t survivor = graph.Links()[good].active ? good : bad;
  EXPECT_TRUE(graph.IsBridge(survivor));
  EXPECT_FALSE(graph.IsBridge(survivor == good ? bad : good));  // inactive
  EXPECT_EQ(graph.NumActiveLinks(), 2u);
  EXPECT_EQ(graph.Links()[survivor].covariance_scale, 128.0);
  // From now on it has no error: its scale comes back to 1 and stays there.
  const std::vector<double> expected_scales = {64, 32, 16, 8, 4, 2, 1, 1, 1, 1};
  for (double expected : expected_scales) {
    graph.Optimize();
    EXPECT_TRUE(graph.Links()[survivor].active);
    EXPECT_EQ(graph.Links()[survivor].covariance_scale, expected);
    EXPECT_LT(graph.Links()[survivor].error_m, 1e-6);
  }
  EXPECT_TRUE(graph.Pose(2).isApprox(step * graph.Links()[survivor].link.from_T_to, 1e-6));
}

TEST(PoseGraph, LoopLinksAreRemovedBeforeSequentialOnes) {
  // The same conflict, the wrong one a loop link: the odometry link survives.
  PoseGraph graph;
  const Matrix6d info = DiagonalInformation(0.01, 0.5);
  const Eigen::Isometry3d step = MakePose({0, 1, 0}, -20, {0, 0, 0.4});
  Eigen::Isometry3d wrong_step = step;
  wrong_step.translation().x() -= 1.0;
  for (int i = 0; i < 2; ++i) graph.AddNode(Eigen::Isometry3d::Identity());
  const size_t loop = graph.AddLink(MakeLink(0, 1, wrong_step, info, false));
  const size_t odometry = graph.AddLink(MakeLink(0, 1, step, info, true));
  for (int call = 0; call < 10; ++call) graph.Optimize();
  EXPECT_FALSE(graph.Links()[loop].active);
  EXPECT_TRUE(graph.Links()[odometry].active);
  EXPECT_TRUE(graph.Pose(1).isApprox(step, 1e-6));
}

TEST(PoseGraph, IsBridgeOnHandMadeGraphs) {
  PoseGraph graph;
  for (int i = 0; i < 8; ++i) graph.AddNode(Eigen::Isometry3d::Identity());
  const Matrix6d info = Matrix6d::Identity();
  const Eigen::Isometry3d id = Eigen::Isometry3d::Identity();
  // A triangle 0-1-2, a tail 2-3-4 and a parallel pair 4=5.
  const size_t l01 = graph.AddLink(MakeLink(0, 1, id, info, true));
  const size_t l12 = graph.AddLink(MakeLink(1, 2, id, info, true));
  const size_t l20 = graph.AddLink(MakeLink(2, 0, id, info, false));
  const size_t l23 = graph.AddLink(MakeLink(2, 3, id, info, true));
  const size_t l34 = graph.AddLink(MakeLink(3, 4, id, info, true));
  const size_t l45a = graph.AddLink(MakeLink(4, 5, id, info, true));
  const size_t l45b = graph.AddLink(MakeLink(5, 4, id, info, false));
  for (size_t l : {l01, l12, l20, l45a, l45b}) EXPECT_FALSE(graph.IsBridge(l)) << l;
  for (size_t l : {l23, l34}) EXPECT_TRUE(graph.IsBridge(l)) << l;
  EXPECT_THROW(graph.IsBridge(graph.Links().size()), std::invalid_argument);
  // A cycle through the tail makes it bridge-free.
  const size_t l53 = graph.AddLink(MakeLink(5, 3, id, info, false));
  EXPECT_FALSE(graph.IsBridge(l34));
  EXPECT_TRUE(graph.IsBridge(l23));
  EXPECT_FALSE(graph.IsBridge(l53));
  // A second component: its only link is a bridge.
  const size_t l67 = graph.AddLink(MakeLink(6, 7, id, info, true));
  EXPECT_TRUE(graph.IsBridge(l67));
  EXPECT_TRUE(graph.IsBridge(l23));
}

TEST(PoseGraph, TheFirstNodeIsFixedAndEachComponentKeepsItsGauge) {
  // Truth: node 0 at `origin`; links consistent with it. Initial guesses off.
  const Eigen::Isometry3d origin = MakePose({1, 2, 3}, 30, {1, -2, 0.5});
  const Eigen::Isometry3d m01 = MakePose({0, 0, 1}, 20, {1, 0, 0});
  const Eigen::Isometry3d m12 = MakePose({0, 1, 0}, -15, {0, 0.8, 0.1});
  const Eigen::Isometry3d m34 = MakePose({1, 0, 0}, 45, {0.3, 0.2, 0.1});
  PoseGraph graph;
  graph.AddNode(origin);
  graph.AddNode(origin * m01 * MakePose({1, 1, 0}, 5, {0.1, 0.2, -0.1}));
  graph.AddNode(Eigen::Isometry3d::Identity());
  const Eigen::Isometry3d third = MakePose({0, 1, 1}, 70, {5, 5, 5});
  graph.AddNode(third);  // a second component: 3-4
  graph.AddNode(Eigen::Isometry3d::Identity());
  const Eigen::Isometry3d lonely = MakePose({1, 0, 1}, 12, {-1, -1, -1});
  graph.AddNode(lonely);  // no links at all
  const Matrix6d info = DiagonalInformation(0.01, 1);
  graph.AddLink(MakeLink(0, 1, m01, info, true));
  graph.AddLink(MakeLink(1, 2, m12, info, true));
  graph.AddLink(MakeLink(0, 2, m01 * m12, info, false));
  graph.AddLink(MakeLink(3, 4, m34, info, true));
  const PoseGraphSummary summary = graph.Optimize();
  EXPECT_TRUE(summary.converged);
  EXPECT_EQ(graph.Pose(0).matrix(), origin.matrix());  // bit for bit
  EXPECT_TRUE(graph.Pose(1).isApprox(origin * m01, 1e-8));
  EXPECT_TRUE(graph.Pose(2).isApprox(origin * m01 * m12, 1e-8));
  EXPECT_EQ(graph.Pose(3).matrix(), third.matrix());
  EXPECT_TRUE(graph.Pose(4).isApprox(third * m34, 1e-8));
  EXPECT_EQ(graph.Pose(5).matrix(), lonely.matrix());
  EXPECT_LT(summary.final_cost, 1e-12);
  EXPECT_GT(summary.initial_cost, 1.0);
}

TEST(PoseGraph, APerfectGraphStaysPut) {
  const SquareLoop s = MakeSquareLoop(false, 3);
  PoseGraphOptions options;
  options.max_rounds = 5;  // nothing to adapt: one solve
  PoseGraph graph(options);
  for (const auto& pose : s.truth) graph.AddNode(pose);
  for (auto link : s.links) {
    link.from_T_to = s.truth[link.from].inverse() * s.truth[link.to];  // exact measurements
    graph.AddLink(link);
  }
  const PoseGraphSummary summary = graph.Optimize();
  EXPECT_EQ(summary.solves, 1);
  EXPECT_EQ(summary.links_grown, 0);
  EXPECT_EQ(summary.links_removed, 0);
  EXPECT_LT(summary.initial_cost, 1e-16);
  EXPECT_LT(summary.final_cost, 1e-16);
  for (uint32_t i = 0; i < s.truth.size(); ++i) {
    EXPECT_LT((graph.Pose(i).matrix() - s.truth[i].matrix()).cwiseAbs().maxCoeff(), 1e-9) << i;
  }
  for (const auto& state : graph.Links()) {
    EXPECT_LT(state.error_m, 1e-9);
    EXPECT_LT(state.error_deg, 1e-7);
    EXPECT_EQ(state.age, 1);
  }
}

TEST(PoseGraph, TwoConflictingLinksMeetWhereTheirInformationSays) {
  // Node 0 fixed at the identity, so T_01 = pose of node 1. With the same
  // measured rotation and block-diagonal information the rotation is exact and
  // the translation is the information-weighted mean (A₁+A₂)⁻¹(A₁m₁ + A₂m₂),
  // with full (correlated) 3×3 blocks A: this needs UᵀU = Ω exactly.
  Eigen::Matrix3d a1;
  a1 << 400, 120, -50, 120, 300, 80, -50, 80, 200;
  Eigen::Matrix3d a2;
  a2 << 100, -30, 10, -30, 250, 0, 10, 0, 900;
  Matrix6d info1 = Matrix6d::Zero();
  Matrix6d info2 = Matrix6d::Zero();
  info1.topLeftCorner<3, 3>() = a1;
  info2.topLeftCorner<3, 3>() = a2;
  info1.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * 1e4;
  info2.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * 3e4;
  const Eigen::Isometry3d m1 = MakePose({1, 1, 0}, 25, {1.0, 0.2, 0.0});
  Eigen::Isometry3d m2 = m1;
  m2.translation() = Eigen::Vector3d(1.3, -0.1, 0.4);
  PoseGraphOptions options;
  options.adapt_covariances = false;
  PoseGraph graph(options);
  graph.AddNode(Eigen::Isometry3d::Identity());
  graph.AddNode(Eigen::Isometry3d::Identity());
  graph.AddLink(MakeLink(0, 1, m1, info1, false));
  graph.AddLink(MakeLink(0, 1, m2, info2, false));
  graph.Optimize();
  const Eigen::Vector3d expected = (a1 + a2).inverse() * (a1 * m1.translation() + a2 * m2.translation());
  EXPECT_LT((graph.Pose(1).translation() - expected).norm(), 1e-8);
  EXPECT_LT(RotationAngleDeg(graph.Pose(1).inverse() * m1), 1e-4);
}

TEST(PoseGraph, CoupledInformationMatchesTheLinearisedSolution) {
  // Two links 0→1 that differ by small perturbations δ₁, δ₂ of a reference
  // with translation-rotation coupling in Ω: to first order the solution is
  // the perturbation (Ω₁+Ω₂)⁻¹(Ω₁δ₁ + Ω₂δ₂) (the header's convention).
  Rng rng(17);
  const auto random_spd = [&]() {
    Matrix6d a;
    for (int i = 0; i < 36; ++i) a(i / 6, i % 6) = rng.Normal(0, 1);
    Vector6d scale;
    scale << 100, 100, 100, 1000, 1000, 1000;  // ~1 cm, ~0.06° standard deviations
    return Matrix6d(scale.asDiagonal() * (a * a.transpose() + Matrix6d::Identity()) * scale.asDiagonal());
  };
  const Matrix6d info1 = random_spd();
  const Matrix6d info2 = random_spd();
  ASSERT_GT(std::abs(info1(0, 4)), 1.0);  // coupled indeed
  const Eigen::Isometry3d reference = MakePose({0.3, -1, 0.7}, 50, {0.8, -0.4, 0.3});
  Vector6d d1;
  d1 << 0.004, -0.002, 0.003, 0.002, -0.001, 0.0015;
  Vector6d d2;
  d2 << -0.003, 0.001, 0.002, -0.001, 0.002, 0.0005;
  PoseGraphOptions options;
  options.adapt_covariances = false;
  PoseGraph graph(options);
  graph.AddNode(Eigen::Isometry3d::Identity());
  graph.AddNode(reference);
  graph.AddLink(MakeLink(0, 1, Perturb(reference, d1), info1, false));
  graph.AddLink(MakeLink(0, 1, Perturb(reference, d2), info2, false));
  graph.Optimize();
  const Vector6d expected = (info1 + info2).ldlt().solve(info1 * d1 + info2 * d2);
  const Vector6d got = Delta(graph.Pose(1), reference);
  EXPECT_LT((got - expected).norm(), 0.02 * (d1 - d2).norm()) << got.transpose() << "\n"
                                                              << expected.transpose();
}

// ½Σ‖U·e‖² over the links, e as documented in PoseGraph::Optimize, written
// here independently of the implementation.
double GraphCost(const std::vector<Eigen::Isometry3d>& poses, const std::vector<PoseGraphLink>& links) {
  double cost = 0;
  for (const auto& link : links) {
    const Eigen::Isometry3d estimate = poses[link.from].inverse() * poses[link.to];
    Eigen::Quaterniond q =
        Eigen::Quaterniond(estimate.linear()) * Eigen::Quaterniond(link.from_T_to.linear()).conjugate();
    if (q.w() < 0) q.coeffs() *= -1;
    Vector6d e;
    e << estimate.translation() - link.from_T_to.translation(), 2 * q.vec();
    cost += 0.5 * e.dot(link.information * e);
  }
  return cost;
}

// The norm of the numerical gradient of GraphCost over the poses of nodes >= 1.
double GradientNorm(const std::vector<Eigen::Isometry3d>& at, const std::vector<PoseGraphLink>& links) {
  double sum = 0;
  for (size_t node = 1; node < at.size(); ++node) {
    for (int k = 0; k < 6; ++k) {
      Vector6d d = Vector6d::Zero();
      d(k) = 1e-6;
      std::vector<Eigen::Isometry3d> plus = at;
      std::vector<Eigen::Isometry3d> minus = at;
      plus[node] = Perturb(at[node], d);
      minus[node] = Perturb(at[node], -d);
      const double g = (GraphCost(plus, links) - GraphCost(minus, links)) / 2e-6;
      sum += g * g;
    }
  }
  return std::sqrt(sum);
}

TEST(PoseGraph, TheSolutionIsAStationaryPointOfTheDocumentedCost) {
  // Conflicting, non-linear graphs: the numerical gradient of the documented
  // cost over every free pose vanishes at the solution, which checks the
  // residual, its Jacobians and the weighting together. (1) the square loop
  // with its 1 m outlier kept; (2) two links that disagree by 60° in rotation,
  // with correlated information.
  Rng rng(8);
  Matrix6d a;
  for (int i = 0; i < 36; ++i) a(i / 6, i % 6) = rng.Normal(0, 1);
  const Matrix6d coupled = a * a.transpose() + Matrix6d::Identity();
  const std::vector<PoseGraphLink> conflict = {
      MakeLink(0, 1, MakePose({0, 0, 1}, 0, {1, 0, 0}), coupled, true),
      MakeLink(0, 1, MakePose({1, 1, 1}, 60, {1, 0.5, 0}), DiagonalInformation(0.5, 30), false)};
  const SquareLoop square = MakeSquareLoop(true, 4);
  struct Case {
    std::vector<Eigen::Isometry3d> initial;
    std::vector<PoseGraphLink> links;
  };
  const std::vector<Case> cases = {
      {square.initial, square.links},
      {{Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()}, conflict}};
  for (const Case& c : cases) {
    PoseGraphOptions options;
    options.adapt_covariances = false;
    options.max_iterations = 100;
    PoseGraph graph(options);
    for (const auto& pose : c.initial) graph.AddNode(pose);
    for (const auto& link : c.links) graph.AddLink(link);
    const PoseGraphSummary summary = graph.Optimize();
    std::vector<Eigen::Isometry3d> solution;
    for (uint32_t i = 0; i < graph.NumNodes(); ++i) solution.push_back(graph.Pose(i));
    EXPECT_NEAR(summary.initial_cost, GraphCost(c.initial, c.links), 1e-6 * summary.initial_cost);
    EXPECT_NEAR(summary.final_cost, GraphCost(solution, c.links), 1e-6 * summary.final_cost);
    const double initial_gradient = GradientNorm(c.initial, c.links);
    EXPECT_LT(GradientNorm(solution, c.links), 1e-3 * initial_gradient) << initial_gradient;
  }
}

TEST(PoseGraph, CovarianceScalesFollowTheRule) {
  // One link against an exact one with 9× its information: the weak link
  // carries 0.9 of a 1 m conflict, the strong one 0.1.
  PoseGraphOptions options;
  options.covariance_growth = 4;
  options.max_covariance_scale = 1e6;
  PoseGraph graph(options);
  graph.AddNode(Eigen::Isometry3d::Identity());
  graph.AddNode(Eigen::Isometry3d::Identity());
  const Eigen::Isometry3d m = MakePose({0, 0, 1}, 0, {1, 0, 0});
  const Eigen::Isometry3d m_off = MakePose({0, 0, 1}, 0, {2, 0, 0});
  const size_t strong = graph.AddLink(MakeLink(0, 1, m, Matrix6d::Identity() * 900, true));
  const size_t weak = graph.AddLink(MakeLink(0, 1, m_off, Matrix6d::Identity() * 100, false));
  graph.Optimize();
  EXPECT_NEAR(graph.Links()[strong].error_m, 0.1, 1e-6);
  EXPECT_NEAR(graph.Links()[weak].error_m, 0.9, 1e-6);
  EXPECT_EQ(graph.Links()[strong].covariance_scale, 1.0);  // below 0.3 m: not below 1
  EXPECT_EQ(graph.Links()[weak].covariance_scale, 4.0);
  graph.Optimize();  // weak information 25 vs 900: error 1·900/925
  EXPECT_NEAR(graph.Links()[weak].error_m, 900.0 / 925.0, 1e-6);
  EXPECT_EQ(graph.Links()[weak].covariance_scale, 16.0);
  EXPECT_EQ(graph.Links()[weak].age, 2);

  // A rotation threshold, when set, triggers growth on its own.
  PoseGraphOptions rotation;
  rotation.error_threshold_deg = 2;
  PoseGraph g2(rotation);
  g2.AddNode(Eigen::Isometry3d::Identity());
  g2.AddNode(Eigen::Isometry3d::Identity());
  g2.AddLink(MakeLink(0, 1, MakePose({0, 0, 1}, 0, {0.1, 0, 0}), Matrix6d::Identity(), true));
  g2.AddLink(MakeLink(0, 1, MakePose({0, 0, 1}, 10, {0.1, 0, 0}), Matrix6d::Identity(), false));
  g2.Optimize();
  EXPECT_NEAR(g2.Links()[0].error_deg, 5, 0.05);
  EXPECT_LT(g2.Links()[0].error_m, 1e-6);
  EXPECT_EQ(g2.Links()[0].covariance_scale, 2.0);
  EXPECT_EQ(g2.Links()[1].covariance_scale, 2.0);
}

TEST(PoseGraph, NothingToOptimise) {
  PoseGraph empty;
  EXPECT_EQ(empty.Optimize().solves, 0);
  PoseGraph lonely;
  lonely.AddNode(MakePose({1, 0, 0}, 3, {1, 2, 3}));
  const PoseGraphSummary summary = lonely.Optimize();
  EXPECT_EQ(summary.solves, 0);
  EXPECT_TRUE(summary.converged);
}

TEST(PoseGraph, BadArgumentsThrow) {
  PoseGraph graph;
  EXPECT_THROW(graph.Pose(0), std::invalid_argument);
  graph.AddNode(Eigen::Isometry3d::Identity());
  graph.AddNode(Eigen::Isometry3d::Identity());
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2;
  EXPECT_THROW(graph.AddNode(scaled), std::invalid_argument);
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(graph.AddNode(nan), std::invalid_argument);
  EXPECT_THROW(graph.SetPose(0, nan), std::invalid_argument);
  EXPECT_THROW(graph.SetPose(2, Eigen::Isometry3d::Identity()), std::invalid_argument);
  EXPECT_THROW(graph.Pose(2), std::invalid_argument);

  const auto expect_bad_link = [&](PoseGraphLink link, const std::string& message) {
    try {
      graph.AddLink(link);
      ADD_FAILURE() << "no exception for " << message;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  };
  PoseGraphLink link;
  link.from = 0;
  link.to = 1;
  PoseGraphLink l = link;
  l.to = 2;
  expect_bad_link(l, "link.to: expected a node id < 2, got 2");
  l = link;
  l.from = 5;
  expect_bad_link(l, "link.from: expected a node id < 2, got 5");
  l = link;
  l.to = 0;
  expect_bad_link(l, "link.to: expected a node other than link.from, got 0");
  l = link;
  l.information(2, 2) = std::numeric_limits<double>::infinity();
  expect_bad_link(l, "link.information: expected finite entries");
  l = link;
  l.information(0, 1) = 0.5;
  expect_bad_link(l, "link.information: expected a symmetric matrix");
  l = link;
  l.information(4, 4) = -1;
  expect_bad_link(l, "link.information: expected a positive definite matrix");
  l = link;
  l.information(5, 5) = 0;
  expect_bad_link(l, "link.information: expected a positive definite matrix");
  l = link;
  l.from_T_to = scaled;
  expect_bad_link(l, "link.from_T_to: expected a finite rigid transform");
  EXPECT_EQ(graph.Links().size(), 0u);
  EXPECT_EQ(graph.AddLink(link), 0u);

  const auto expect_bad_options = [](auto mutate) {
    PoseGraphOptions o;
    mutate(o);
    EXPECT_THROW(o.Validate(), std::invalid_argument);
    EXPECT_THROW(PoseGraph{o}, std::invalid_argument);
  };
  EXPECT_NO_THROW(PoseGraphOptions{}.Validate());
  expect_bad_options([](PoseGraphOptions& o) { o.max_iterations = 0; });
  expect_bad_options([](PoseGraphOptions& o) { o.error_threshold_m = 0; });
  expect_bad_options(
      [](PoseGraphOptions& o) { o.error_threshold_m = std::numeric_limits<double>::quiet_NaN(); });
  expect_bad_options([](PoseGraphOptions& o) { o.error_threshold_deg = -1; });
  expect_bad_options([](PoseGraphOptions& o) { o.covariance_growth = 1; });
  expect_bad_options(
      [](PoseGraphOptions& o) { o.covariance_growth = std::numeric_limits<double>::infinity(); });
  expect_bad_options([](PoseGraphOptions& o) { o.max_covariance_scale = 0.5; });
  expect_bad_options([](PoseGraphOptions& o) { o.max_rounds = 0; });
  expect_bad_options([](PoseGraphOptions& o) { o.threads = 0; });
}

}  // namespace
}  // namespace lowvis::slam
