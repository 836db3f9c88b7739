// Google Benchmark of the SLAM back end: lowvis::slam::PoseGraph::Optimize on
// keyframe graphs of 100, 300 and 1000 nodes, 1 and 2 Ceres threads.
//
// The graph: a hand-held camera walking laps of a 1.6 m-radius loop round a
// room (10 m per lap, a keyframe every 0.1 m, with height and gaze wobble),
// odometry links from each keyframe to the previous 1-3 (σ 1 cm, 0.5° per
// link), and up to 3 loop links per keyframe to earlier-lap keyframes within
// 0.3 m and 20° (σ 2 cm, 1°). Initial guess: dead reckoning along the
// previous-keyframe links.
//  - BM_OptimizeColdStart: one Optimize call from dead reckoning.
//  - BM_OptimizeIncremental: the back end's real case: the graph optimised up to
//    node n-2, then node n-1 added with its links and Optimize called.
// Counters: nodes, links, LM iterations, position RMSE against the generated
// ground truth after the call (metres).
//
// Run: flock /tmp/lowvis-build.lock cmake --build build --target lowvis_slam_benchmark -j2 &&
//      build/bench/lowvis_slam_benchmark --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "lowvis/core/rng.h"
#include "lowvis/slam/pose_graph.h"

namespace {

using lowvis::slam::PoseGraph;
using lowvis::slam::PoseGraphLink;
using lowvis::slam::PoseGraphOptions;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

struct Scenario {
  std::vector<Eigen::Isometry3d> truth;
  std::vector<PoseGraphLink> links;  // sorted by the later node, so a prefix is a smaller graph
  std::vector<Eigen::Isometry3d> dead_reckoning;
};

Eigen::Isometry3d Perturb(const Eigen::Isometry3d& pose, lowvis::Rng& rng, double sigma_m, double sigma_deg) {
  Vector6d d;
  for (int i = 0; i < 3; ++i) d(i) = rng.Normal(0, sigma_m);
  for (int i = 3; i < 6; ++i) d(i) = rng.Normal(0, sigma_deg * kDeg);
  Eigen::Isometry3d out = pose;
  out.translation() += d.head<3>();
  out.linear() =
      Eigen::AngleAxisd(d.tail<3>().norm(), d.tail<3>().normalized()).toRotationMatrix() * pose.linear();
  return out;
}

Matrix6d Information(double sigma_m, double sigma_deg) {
  Vector6d d;
  d << Eigen::Vector3d::Constant(1 / (sigma_m * sigma_m)),
      Eigen::Vector3d::Constant(1 / (sigma_deg * kDeg * sigma_deg * kDeg));
  return d.asDiagonal();
}

Scenario MakeScenario(int num_nodes) {
  Scenario s;
  lowvis::Rng rng(42);
  const double radius = 1.6;
  const double step = 0.1;
  for (int i = 0; i < num_nodes; ++i) {
    const double angle = i * step / radius;
    const Eigen::Vector3d position(
        radius * std::cos(angle), radius * std::sin(angle), 1.4 + 0.1 * std::sin(0.7 * angle));
    // Camera z (optical axis) looks outwards with a slow wobble, y down.
    const Eigen::Vector3d forward =
        Eigen::AngleAxisd(0.3 * std::sin(1.3 * angle), Eigen::Vector3d::UnitZ()) *
        Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.15 * std::sin(2.1 * angle));
    const Eigen::Vector3d z = forward.normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() << x, z.cross(x), z;
    pose.translation() = position;
    s.truth.push_back(pose);
  }
  const Matrix6d odometry_info = Information(0.01, 0.5);
  const Matrix6d loop_info = Information(0.02, 1.0);
  const auto relative = [&](int a, int b) { return s.truth[a].inverse() * s.truth[b]; };
  for (int b = 1; b < num_nodes; ++b) {
    const int window = 1 + (b % 3);  // 1-3 previous keyframes
    for (int a = std::max(0, b - window); a < b; ++a) {
      PoseGraphLink link;
      link.from = a;
      link.to = b;
      link.from_T_to = Perturb(relative(a, b), rng, 0.01, 0.5);
      link.information = odometry_info;
      link.sequential = true;
      s.links.push_back(link);
    }
    std::vector<int> candidates;
    for (int a = 0; a + 30 < b; ++a) {
      const Eigen::Isometry3d r = relative(a, b);
      const double angle_deg = Eigen::AngleAxisd(r.linear()).angle() / kDeg;
      if (r.translation().norm() < 0.3 && angle_deg < 20) candidates.push_back(a);
    }
    std::shuffle(candidates.begin(), candidates.end(), rng.engine());
    for (size_t k = 0; k < std::min<size_t>(3, candidates.size()); ++k) {
      PoseGraphLink link;
      link.from = candidates[k];
      link.to = b;
      link.from_T_to = Perturb(relative(candidates[k], b), rng, 0.02, 1.0);
      link.information = loop_info;
      s.links.push_back(link);
    }
  }
  s.dead_reckoning.push_back(s.truth[0]);
  for (const auto& link : s.links) {
    if (link.sequential && link.to == link.from + 1 && link.to == s.dead_reckoning.size()) {
      s.dead_reckoning.push_back(s.dead_reckoning.back() * link.from_T_to);
    }
  }
  return s;
}

const Scenario& CachedScenario(int num_nodes) {
  static std::vector<std::pair<int, Scenario>> cache;
  for (const auto& [n, s] : cache) {
    if (n == num_nodes) return s;
  }
  cache.emplace_back(num_nodes, MakeScenario(num_nodes));
  return cache.back().second;
}

double PositionRmse(const PoseGraph& graph, const Scenario& s) {
  double sum = 0;
  for (uint32_t i = 0; i < graph.NumNodes(); ++i) {
    sum += (graph.Pose(i).translation() - s.truth[i].translation()).squaredNorm();
  }
  return std::sqrt(sum / graph.NumNodes());
}

void SetCounters(benchmark::State& state, const PoseGraph& graph, const Scenario& s, int iterations) {
  state.counters["nodes"] = static_cast<double>(graph.NumNodes());
  state.counters["links"] = static_cast<double>(graph.NumActiveLinks());
  state.counters["lm_iters"] = iterations;
  state.counters["rmse_m"] = PositionRmse(graph, s);
}

void BM_OptimizeColdStart(benchmark::State& state) {
  const Scenario& s = CachedScenario(static_cast<int>(state.range(0)));
  PoseGraphOptions options;
  options.threads = static_cast<int>(state.range(1));
  PoseGraph initial(options);
  for (const auto& pose : s.dead_reckoning) initial.AddNode(pose);
  for (const auto& link : s.links) initial.AddLink(link);
  PoseGraph graph = initial;
  int iterations = 0;
  for (auto _ : state) {
    state.PauseTiming();
    graph = initial;
    state.ResumeTiming();
    iterations = graph.Optimize().iterations;
  }
  SetCounters(state, graph, s, iterations);
}
BENCHMARK(BM_OptimizeColdStart)
    ->ArgsProduct({{100, 300, 1000}, {1, 2}})
    ->ArgNames({"nodes", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_OptimizeIncremental(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Scenario& s = CachedScenario(n);
  PoseGraphOptions options;
  options.threads = static_cast<int>(state.range(1));
  PoseGraph previous(options);
  for (int i = 0; i + 1 < n; ++i) previous.AddNode(s.dead_reckoning[i]);
  size_t k = 0;
  for (; k < s.links.size() && s.links[k].to + 1 < static_cast<uint32_t>(n); ++k)
    previous.AddLink(s.links[k]);
  previous.Optimize();
  previous.Optimize();
  // The new node enters at its odometry prediction from the optimised previous one.
  const Eigen::Isometry3d odometry = s.dead_reckoning[n - 2].inverse() * s.dead_reckoning[n - 1];
  PoseGraph graph = previous;
  int iterations = 0;
  for (auto _ : state) {
    state.PauseTiming();
    graph = previous;
    graph.AddNode(graph.Pose(n - 2) * odometry);
    for (size_t j = k; j < s.links.size(); ++j) graph.AddLink(s.links[j]);
    state.ResumeTiming();
    iterations = graph.Optimize().iterations;
  }
  SetCounters(state, graph, s, iterations);
}
BENCHMARK(BM_OptimizeIncremental)
    ->ArgsProduct({{100, 300, 1000}, {1, 2}})
    ->ArgNames({"nodes", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
