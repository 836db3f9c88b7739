#include "lowvis/slam/pose_graph.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "lowvis/core/error.h"
#include "lowvis/core/timer.h"
#include "lowvis/geometry/rigid_transform.h"

// Debian's CHOLMOD (SuiteSparse 5.12) runs its supernodal factorisation with a
// fixed team of 4 OpenMP threads, whatever OMP_NUM_THREADS says; on a loaded
// 2-core machine the extra threads more than double the wall time of a solve.
// With OpenMP's dynamic adjustment on in the solving thread, libgomp sizes each
// team to the idle cores instead. libgomp is linked through CHOLMOD, so the
// call is made through a weak reference: a build without it skips the call.
extern "C" void omp_set_dynamic(int dynamic_threads) __attribute__((weak));

namespace lowvis::slam {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
// A node's Ceres parameter block: x y z, then the quaternion qx qy qz qw
// (Eigen's coefficient order, as EigenQuaternionManifold expects).
using PoseBlock = std::array<double, 7>;
Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v(2), v(1), v(2), 0, -v(0), -v(1), v(0), 0;
  return m;
}

// The tangent space of a pose block: [δp; δθ] with p' = p + δp and
// q' = Exp(δθ)·q (world-frame rotation increment).
//
// Ceres multiplies each cost function's ambient Jacobian (6×7) by PlusJacobian
// (7×6). LinkCost below writes the tangent Jacobian into the first six columns
// of its "ambient" Jacobian and zeros into the seventh, so PlusJacobian is
// [I₆; 0] and the product is the exact tangent Jacobian, with no per-residual
// quaternion chain rule. MinusJacobian is the matching [I₆ 0].
class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    const Eigen::Map<const Eigen::Vector3d> p(x);
    const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
    const Eigen::Map<const Eigen::Vector3d> dp(delta);
    const Eigen::Map<const Eigen::Vector3d> dtheta(delta + 3);
    Eigen::Map<Eigen::Vector3d> p_out(x_plus_delta);
    Eigen::Map<Eigen::Quaterniond> q_out(x_plus_delta + 3);
    p_out = p + dp;
    const double angle = dtheta.norm();
    Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
    if (angle > 0) dq = Eigen::Quaterniond(Eigen::AngleAxisd(angle, dtheta / angle));
    q_out = (dq * q).normalized();
    return true;
  }

  bool PlusJacobian(const double* /*x*/, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    j.topRows<6>().setIdentity();
    return true;
  }

  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    const Eigen::Map<const Eigen::Quaterniond> q_y(y + 3);
    const Eigen::Map<const Eigen::Quaterniond> q_x(x + 3);
    const Eigen::AngleAxisd rotation(q_y * q_x.conjugate());
    Eigen::Map<Eigen::Matrix<double, 6, 1>> out(y_minus_x);
    out.head<3>() = Eigen::Map<const Eigen::Vector3d>(y) - Eigen::Map<const Eigen::Vector3d>(x);
    out.tail<3>() = rotation.angle() * rotation.axis();  // angle in [0, π]
    return true;
  }

  bool MinusJacobian(const double* /*x*/, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    j.leftCols<6>().setIdentity();
    return true;
  }
};

// Residual of one link at poses a (`from`) and b (`to`):
//   T_ab = T_a⁻¹·T_b,  e = [t_ab − t_meas; 2·vec(q_e)],  q_e = q_ab·q_meas⁻¹ (w >= 0),
//   r = U·e,
// so e is [δt; δθ] of T_ab against the measurement to first order, the
// convention of PoseGraphLink::information. Analytic Jacobians in the tangent
// space of PoseManifold, with d = p_b − p_a and (w, v) = q_e:
//   ∂t_ab/∂δp_a = −R_aᵀ, ∂t_ab/∂δθ_a = R_aᵀ[d]×, ∂t_ab/∂δp_b = R_aᵀ,
//   ∂(2vec q_e)/∂δθ_b = (wI − [v]×)·R_aᵀ = −∂(2vec q_e)/∂δθ_a,
// because Exp(δθ_b) on q_b (or Exp(−δθ_a) via q_a⁻¹) left-multiplies q_e by
// Exp(R_aᵀ·δθ) and [1, φ/2]⊗[w, v] has vector part v + ½wφ + ½φ×v = v + ½(wI − [v]×)φ.
class LinkCost final : public ceres::SizedCostFunction<6, 7, 7> {
 public:
  LinkCost(const Eigen::Isometry3d& from_T_to, const Matrix6d& sqrt_information)
      : t_meas_(from_T_to.translation()),
        q_meas_inverse_(Eigen::Quaterniond(from_T_to.linear()).conjugate()),
        sqrt_information_(sqrt_information) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> p_a(parameters[0]);
    const Eigen::Map<const Eigen::Quaterniond> q_a(parameters[0] + 3);
    const Eigen::Map<const Eigen::Vector3d> p_b(parameters[1]);
    const Eigen::Map<const Eigen::Quaterniond> q_b(parameters[1] + 3);

    const Eigen::Matrix3d r_a_transpose = q_a.toRotationMatrix().transpose();
    const Eigen::Vector3d d = p_b - p_a;
    Eigen::Quaterniond q_error = q_a.conjugate() * q_b * q_meas_inverse_;
    if (q_error.w() < 0) q_error.coeffs() = -q_error.coeffs();

    Eigen::Matrix<double, 6, 1> error;
    error.head<3>() = r_a_transpose * d - t_meas_;
    error.tail<3>() = 2.0 * q_error.vec();
    Eigen::Map<Eigen::Matrix<double, 6, 1>> residual(residuals);
    residual = sqrt_information_ * error;
    if (jacobians == nullptr) return true;

    const Eigen::Matrix3d rotation_block =
        (q_error.w() * Eigen::Matrix3d::Identity() - Skew(q_error.vec())) * r_a_transpose;
    for (int k = 0; k < 2; ++k) {
      if (jacobians[k] == nullptr) continue;
      Matrix6d tangent = Matrix6d::Zero();
      if (k == 0) {
        tangent.topLeftCorner<3, 3>() = -r_a_transpose;
        tangent.topRightCorner<3, 3>() = r_a_transpose * Skew(d);
        tangent.bottomRightCorner<3, 3>() = -rotation_block;
      } else {
        tangent.topLeftCorner<3, 3>() = r_a_transpose;
        tangent.bottomRightCorner<3, 3>() = rotation_block;
      }
      Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> j(jacobians[k]);
      j.leftCols<6>() = sqrt_information_ * tangent;
      j.col(6).setZero();
    }
    return true;
  }

 private:
  Eigen::Vector3d t_meas_;
  Eigen::Quaterniond q_meas_inverse_;
  Matrix6d sqrt_information_;  // upper Cholesky factor U of information/scale
};

PoseBlock ToBlock(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  return {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
}

Eigen::Isometry3d FromBlock(const PoseBlock& block) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(block[6], block[3], block[4], block[5]).normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(block[0], block[1], block[2]);
  return pose;
}

// Adjacency of the active links: per node, (neighbour, link index).
std::vector<std::vector<std::pair<uint32_t, uint32_t>>> ActiveAdjacency(size_t num_nodes,
                                                                        const std::vector<LinkState>& links) {
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> adjacency(num_nodes);
  for (size_t i = 0; i < links.size(); ++i) {
    if (!links[i].active) continue;
    const auto& l = links[i].link;
    adjacency[l.from].emplace_back(l.to, static_cast<uint32_t>(i));
    adjacency[l.to].emplace_back(l.from, static_cast<uint32_t>(i));
  }
  return adjacency;
}

void CheckNodePose(const Eigen::Isometry3d& pose, const char* argument) {
  LOWVIS_CHECK_ARG(
      IsRigid(pose), argument, "a finite rigid transform", "\n" + internal::ToText(pose.matrix()));
}

}  // namespace

void PoseGraphOptions::Validate() const {
  LOWVIS_CHECK_ARG(max_iterations >= 1, "PoseGraphOptions::max_iterations", ">= 1", max_iterations);
  LOWVIS_CHECK_ARG(error_threshold_m > 0, "PoseGraphOptions::error_threshold_m", "> 0", error_threshold_m);
  LOWVIS_CHECK_ARG(error_threshold_deg > 0,
                   "PoseGraphOptions::error_threshold_deg",
                   "> 0 (infinity disables it)",
                   error_threshold_deg);
  LOWVIS_CHECK_ARG(std::isfinite(covariance_growth) && covariance_growth > 1,
                   "PoseGraphOptions::covariance_growth",
                   "a finite value > 1",
                   covariance_growth);
  LOWVIS_CHECK_ARG(std::isfinite(max_covariance_scale) && max_covariance_scale >= 1,
                   "PoseGraphOptions::max_covariance_scale",
                   "a finite value >= 1",
                   max_covariance_scale);
  LOWVIS_CHECK_ARG(max_rounds >= 1, "PoseGraphOptions::max_rounds", ">= 1", max_rounds);
  LOWVIS_CHECK_ARG(threads >= 1, "PoseGraphOptions::threads", ">= 1", threads);
}

PoseGraph::PoseGraph(PoseGraphOptions options) : options_(options) { options_.Validate(); }

uint32_t PoseGraph::AddNode(const Eigen::Isometry3d& world_from_node) {
  CheckNodePose(world_from_node, "world_from_node");
  LOWVIS_CHECK_ARG(poses_.size() < std::numeric_limits<uint32_t>::max(),
                   "PoseGraph::AddNode",
                   "fewer than 2^32 - 1 nodes",
                   poses_.size());
  poses_.push_back(world_from_node);
  return static_cast<uint32_t>(poses_.size() - 1);
}

size_t PoseGraph::AddLink(const PoseGraphLink& link) {
  const std::string range = "a node id < " + std::to_string(poses_.size());
  LOWVIS_CHECK_ARG(link.from < poses_.size(), "link.from", range, link.from);
  LOWVIS_CHECK_ARG(link.to < poses_.size(), "link.to", range, link.to);
  LOWVIS_CHECK_ARG(link.from != link.to, "link.to", "a node other than link.from", link.to);
  CheckNodePose(link.from_T_to, "link.from_T_to");
  const Matrix6d& info = link.information;
  LOWVIS_CHECK_ARG(info.allFinite(), "link.information", "finite entries", "\n" + internal::ToText(info));
  const double asymmetry = (info - info.transpose()).cwiseAbs().maxCoeff();
  LOWVIS_CHECK_ARG(asymmetry <= 1e-9 * info.cwiseAbs().maxCoeff(),
                   "link.information",
                   "a symmetric matrix",
                   "\n" + internal::ToText(info));
  LinkState state;
  state.link = link;
  state.link.information = 0.5 * (info + info.transpose());
  const Eigen::LLT<Matrix6d> llt(state.link.information);
  const bool positive =
      llt.info() == Eigen::Success && llt.matrixL().toDenseMatrix().diagonal().minCoeff() > 0;
  LOWVIS_CHECK_ARG(positive, "link.information", "a positive definite matrix", "\n" + internal::ToText(info));
  links_.push_back(state);
  return links_.size() - 1;
}

size_t PoseGraph::NumActiveLinks() const {
  return static_cast<size_t>(
      std::count_if(links_.begin(), links_.end(), [](const LinkState& s) { return s.active; }));
}

const Eigen::Isometry3d& PoseGraph::Pose(uint32_t node) const {
  LOWVIS_CHECK_ARG(node < poses_.size(), "node", "a node id < " + std::to_string(poses_.size()), node);
  return poses_[node];
}

void PoseGraph::SetPose(uint32_t node, const Eigen::Isometry3d& world_from_node) {
  LOWVIS_CHECK_ARG(node < poses_.size(), "node", "a node id < " + std::to_string(poses_.size()), node);
  CheckNodePose(world_from_node, "world_from_node");
  poses_[node] = world_from_node;
}

bool PoseGraph::IsBridge(size_t link) const {
  LOWVIS_CHECK_ARG(link < links_.size(), "link", "a link index < " + std::to_string(links_.size()), link);
  if (!links_[link].active) return false;
  return Bridges()[link] != 0;
}

std::vector<uint8_t> PoseGraph::Bridges() const {
  // Tarjan's bridge search, iterative; parallel links are handled by skipping
  // only the tree link itself (not every link to the parent node).
  const auto adjacency = ActiveAdjacency(poses_.size(), links_);
  std::vector<uint8_t> bridge(links_.size(), 0);
  std::vector<int> discovery(poses_.size(), -1);
  std::vector<int> low(poses_.size(), 0);
  struct Frame {
    uint32_t node;
    int64_t parent_link;
    size_t next;
  };
  std::vector<Frame> stack;
  int time = 0;
  for (uint32_t root = 0; root < poses_.size(); ++root) {
    if (discovery[root] >= 0 || adjacency[root].empty()) continue;
    discovery[root] = low[root] = time++;
    stack.push_back({root, -1, 0});
    while (!stack.empty()) {
      Frame& top = stack.back();
      const uint32_t v = top.node;
      if (top.next < adjacency[v].size()) {
        const auto [w, link] = adjacency[v][top.next++];
        if (static_cast<int64_t>(link) == top.parent_link) continue;
        if (discovery[w] < 0) {
          discovery[w] = low[w] = time++;
          stack.push_back({w, static_cast<int64_t>(link), 0});  // invalidates `top`
        } else {
          low[v] = std::min(low[v], discovery[w]);
        }
        continue;
      }
      const int64_t parent_link = top.parent_link;
      stack.pop_back();
      if (stack.empty()) break;
      const uint32_t u = stack.back().node;
      low[u] = std::min(low[u], low[v]);
      if (low[v] > discovery[u]) bridge[static_cast<size_t>(parent_link)] = 1;
    }
  }
  return bridge;
}

void PoseGraph::UpdateErrors() {
  for (auto& state : links_) {
    if (!state.active) continue;
    const Eigen::Isometry3d estimate = poses_[state.link.from].inverse() * poses_[state.link.to];
    state.error_m = (estimate.translation() - state.link.from_T_to.translation()).norm();
    state.error_deg = RotationAngleDeg(state.link.from_T_to.inverse() * estimate);
  }
}

void PoseGraph::Solve(PoseGraphSummary* summary) {
  const auto adjacency = ActiveAdjacency(poses_.size(), links_);
  std::vector<PoseBlock> blocks(poses_.size());
  std::vector<uint8_t> in_problem(poses_.size(), 0);
  for (size_t i = 0; i < poses_.size(); ++i) {
    if (adjacency[i].empty()) continue;
    blocks[i] = ToBlock(poses_[i]);
    in_problem[i] = 1;
  }

  PoseManifold manifold;
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (const auto& state : links_) {
    if (!state.active) continue;
    const Matrix6d information = state.link.information / state.covariance_scale;
    const Matrix6d upper = information.llt().matrixU();  // UᵀU = Ω / scale
    auto* cost = new LinkCost(state.link.from_T_to, upper);
    problem.AddResidualBlock(cost, nullptr, blocks[state.link.from].data(), blocks[state.link.to].data());
  }
  if (problem.NumResidualBlocks() == 0) return;

  // Gauge: the lowest id of each connected component is fixed (node 0 for its own).
  std::vector<uint8_t> seen(poses_.size(), 0);
  std::vector<uint8_t> fixed(poses_.size(), 0);
  std::vector<uint32_t> queue;
  for (uint32_t root = 0; root < poses_.size(); ++root) {
    if (!in_problem[root] || seen[root]) continue;
    problem.SetParameterBlockConstant(blocks[root].data());
    fixed[root] = 1;
    seen[root] = 1;
    queue.assign(1, root);
    while (!queue.empty()) {
      const uint32_t v = queue.back();
      queue.pop_back();
      for (const auto& [w, link] : adjacency[v]) {
        if (!seen[w]) {
          seen[w] = 1;
          queue.push_back(w);
        }
      }
    }
  }
  for (size_t i = 0; i < poses_.size(); ++i) {
    if (in_problem[i]) problem.SetManifold(blocks[i].data(), &manifold);
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  solver_options.max_num_iterations = options_.max_iterations;
  // Near-Gauss-Newton first steps (LM damping 1e-8 of the diagonal instead of
  // Ceres' 1e-4): warm-started solves end in one step, and a cold start from
  // dead reckoning saves a factorisation; rejected steps still shrink it.
  solver_options.initial_trust_region_radius = 1e8;
  solver_options.num_threads = options_.threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  if (omp_set_dynamic != nullptr) omp_set_dynamic(1);  // this thread only (see the top of this file)
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);

  if (summary->solves == 0) summary->initial_cost = ceres_summary.initial_cost;
  summary->final_cost = ceres_summary.final_cost;
  summary->iterations += static_cast<int>(ceres_summary.iterations.size()) - 1;
  summary->converged = ceres_summary.termination_type == ceres::CONVERGENCE;
  ++summary->solves;
  if (ceres_summary.termination_type == ceres::FAILURE) return;  // poses left as they were
  for (size_t i = 0; i < poses_.size(); ++i) {
    if (in_problem[i] && !fixed[i]) poses_[i] = FromBlock(blocks[i]);
  }
  UpdateErrors();
}

bool PoseGraph::Adapt(PoseGraphSummary* summary, bool* removed) {
  *removed = false;
  bool changed = false;
  std::vector<size_t> candidates;
  for (size_t i = 0; i < links_.size(); ++i) {
    LinkState& state = links_[i];
    if (!state.active) continue;
    const bool too_large =
        state.error_m > options_.error_threshold_m || state.error_deg > options_.error_threshold_deg;
    if (too_large) {
      // Capped one step past the limit: a bridge that keeps its error (only
      // possible before convergence) cannot grow without bound.
      state.covariance_scale = std::min(state.covariance_scale * options_.covariance_growth,
                                        options_.max_covariance_scale * options_.covariance_growth);
      ++summary->links_grown;
      changed = true;
    } else if (state.covariance_scale > 1) {
      state.covariance_scale = std::max(1.0, state.covariance_scale / options_.covariance_growth);
      ++summary->links_shrunk;
      changed = true;
    }
    if (state.covariance_scale > options_.max_covariance_scale) candidates.push_back(i);
  }
  // Loop links before sequential ones, larger errors first; each removal is
  // checked against the graph as the previous removals left it.
  std::sort(candidates.begin(), candidates.end(), [this](size_t x, size_t y) {
    const LinkState& a = links_[x];
    const LinkState& b = links_[y];
    if (a.link.sequential != b.link.sequential) return !a.link.sequential;
    if (a.error_m != b.error_m) return a.error_m > b.error_m;
    return x < y;
  });
  for (const size_t i : candidates) {
    if (Bridges()[i]) continue;
    links_[i].active = false;
    ++summary->links_removed;
    *removed = true;
    changed = true;
  }
  return changed;
}

PoseGraphSummary PoseGraph::Optimize() {
  const Timer timer;
  PoseGraphSummary summary;
  for (auto& state : links_) {
    if (state.active) ++state.age;
  }
  bool last_removed = false;
  for (int round = 0; round < options_.max_rounds; ++round) {
    Solve(&summary);
    if (summary.solves == 0 || !options_.adapt_covariances) break;
    if (!Adapt(&summary, &last_removed)) break;
  }
  if (last_removed) Solve(&summary);
  if (summary.solves == 0) summary.converged = true;  // nothing to optimise
  summary.solve_ms = timer.ElapsedMs();
  return summary;
}

}  // namespace lowvis::slam
