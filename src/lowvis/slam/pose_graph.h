// The SLAM back end: a 3-D pose graph solved with Ceres, with the adaptive link
// covariance of Hartmann, Klüssendorff and Maehle (ECMR 2013 / IROS 2013):
// after each optimisation a link whose error exceeds a threshold has its
// covariance scaled up, otherwise down (never below its initial value), and a
// link whose covariance passes a limit is removed unless that would disconnect
// the graph.
//
// Not thread-safe: callers serialise access (the SLAM holds one graph mutex).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace lowvis::slam {

// A relative-pose constraint between two nodes.
struct PoseGraphLink {
  uint32_t from = 0;
  uint32_t to = 0;
  // The pose of `to` in `from`'s frame: inverse(world_from_from) * world_from_to.
  Eigen::Isometry3d from_T_to = Eigen::Isometry3d::Identity();
  // Inverse covariance of from_T_to in the perturbation convention of
  // lowvis/geometry/rigid_transform.h: [δt; δθ] with t' = t + δt and
  // R' = Exp(δθ)·R (translation first; metres, radians). Symmetric positive
  // definite; RigidRansacResult::information is in this convention.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
  bool sequential = false;  // a visual-odometry link (only ever removed if not a bridge, like any link)
};

struct PoseGraphOptions {
  int max_iterations = 20;         // Levenberg-Marquardt iterations per solve
  double error_threshold_m = 0.3;  // a link whose translational error exceeds this grows its covariance
  // A link whose rotational error exceeds this (degrees) grows its covariance
  // too; infinity: translation only, as in the paper.
  double error_threshold_deg = std::numeric_limits<double>::infinity();
  double covariance_growth = 2.0;  // factor k: covariance ×k above the threshold, ÷k (down to ×1) below
  double max_covariance_scale = 64.0;  // a link whose scale exceeds this is removed (unless a bridge)
  bool adapt_covariances = true;       // false: plain optimisation, scales and links untouched
  // Solve→adapt rounds per Optimize call (see PoseGraph::Optimize); 1 applies
  // the rule once per call, as the paper does once per optimisation.
  int max_rounds = 1;
  int threads = 1;  // Ceres threads (Jacobian evaluation and linear solver)

  // Throws std::invalid_argument unless max_iterations >= 1, error thresholds
  // > 0 (not NaN), covariance_growth > 1 and finite, max_covariance_scale >= 1
  // and finite, max_rounds >= 1 and threads >= 1.
  void Validate() const;
};

// A link and its adaptive state.
struct LinkState {
  PoseGraphLink link;  // as added (information is the initial one)
  // covariance = scale · information⁻¹; in [1, max_covariance_scale · k]
  double covariance_scale = 1;
  double error_m = 0;    // ‖t_est − t_meas‖ of from_T_to at the last solution
  double error_deg = 0;  // rotation angle of R_measᵀ·R_est at the last solution
  int age = 0;           // Optimize calls this link has taken part in
  bool active = true;    // false once removed by the adaptive rule
};

struct PoseGraphSummary {
  int iterations = 0;       // Levenberg-Marquardt iterations, all solves of the call together
  int solves = 0;           // Ceres solves in this call (0 when there was nothing to solve)
  double solve_ms = 0;      // wall time of the whole Optimize call (build, solves, adaptation)
  double initial_cost = 0;  // ½Σ‖U·r‖² before the first solve (with the scales it used)
  double final_cost = 0;    // the same after the last solve
  int links_removed = 0;    // links made inactive in this call
  int links_grown = 0;      // covariance scale increases in this call
  int links_shrunk = 0;     // covariance scale decreases in this call
  bool converged = false;   // the last solve met Ceres' convergence tolerances
};

// A pose graph over keyframes. Node ids are 0, 1, 2, ... in the order added.
class PoseGraph {
 public:
  // Throws std::invalid_argument for invalid options.
  explicit PoseGraph(PoseGraphOptions options = {});

  // Adds a node at world_from_node; returns its id. Throws
  // std::invalid_argument unless the pose is finite and rigid.
  uint32_t AddNode(const Eigen::Isometry3d& world_from_node);

  // Adds an active link with covariance scale 1; returns its index into
  // Links(). Throws std::invalid_argument for unknown nodes, from == to, a
  // non-rigid from_T_to, or an information matrix that is not finite,
  // symmetric and positive definite.
  size_t AddLink(const PoseGraphLink& link);

  // Optimises all node poses over the active links, warm-started from the
  // current poses, then applies the adaptive covariance rule.
  //  - Gauge: node 0 is fixed; in a connected component of active links that
  //    does not contain node 0, its lowest-id node is fixed. Nodes without
  //    active links are untouched.
  //  - Residual per link: [t_est − t_meas; 2·vec(q_est·q_measᵀ)], weighted by the
  //    upper Cholesky factor U of information/scale (UᵀU = Ω/scale); Ceres
  //    SPARSE_NORMAL_CHOLESKY on SuiteSparse, no robust loss.
  //  - Adaptation (if options.adapt_covariances): each active link whose
  //    error exceeds a threshold gets scale ×= k, every other scale ÷= k, not
  //    below 1. Links whose scale exceeds max_covariance_scale are then removed
  //    one by one, loop links before sequential ones and larger errors first,
  //    each only if it is not a bridge at that moment.
  //  - Rounds: up to options.max_rounds solve→adapt rounds, stopping early
  //    when a round changed no scale. If the last adaptation removed a link the
  //    graph is solved once more (errors refreshed, no further adaptation), so
  //    the returned poses never carry the pull of a removed link.
  //  - Cost: the Ceres problem is rebuilt on every call (a few ms for
  //    thousands of links); a warm-started call usually takes one
  //    Levenberg-Marquardt step, i.e. one sparse factorisation.
  //  - Side effect: turns on OpenMP's dynamic thread adjustment
  //    (omp_set_dynamic(1)) in the calling thread, so that CHOLMOD's fixed
  //    4-thread teams shrink to the idle cores (see pose_graph.cc).
  PoseGraphSummary Optimize();

  size_t NumNodes() const { return poses_.size(); }
  size_t NumActiveLinks() const;

  // world_from_node of a node. Throws std::invalid_argument for an unknown id.
  const Eigen::Isometry3d& Pose(uint32_t node) const;
  // Overwrites a node's pose (e.g. an external initial guess). Same checks as
  // AddNode, plus the id.
  void SetPose(uint32_t node, const Eigen::Isometry3d& world_from_node);

  const std::vector<LinkState>& Links() const { return links_; }

  // True if `link` is active and removing it would split its connected
  // component of active links in two. Throws std::invalid_argument for an
  // unknown index. O(nodes + links).
  bool IsBridge(size_t link) const;

 private:
  // One Ceres solve over the active links; refreshes every active link's errors.
  void Solve(PoseGraphSummary* summary);
  // Refreshes error_m / error_deg of the active links from the current poses.
  void UpdateErrors();
  // Applies the rule once; returns true if any scale changed or a link was removed.
  bool Adapt(PoseGraphSummary* summary, bool* removed);
  // Bridge flags for all links given the current active set.
  std::vector<uint8_t> Bridges() const;

  PoseGraphOptions options_;
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<LinkState> links_;
};

}  // namespace lowvis::slam
