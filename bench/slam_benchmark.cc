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
//
// Google Benchmark of the SLAM front end (issue 18's target: >= 30 fps on
// 640x480 on one core with ORB or BAD at 1000 features), on the 200 real
// frames of ../shared/data/tum_fr1_rpy_part1 (found by
// lowvis::FindDataset; every front-end benchmark is skipped with a message
// when it is absent), preloaded into memory:
//  - BM_FrontEnd/<descriptor>: one frame per iteration, what SlamSystem's
//    front end does for it: ExtractFrameFeatures (the BGR frame as RunSlam
//    hands it over, with its depth) + Odometry::Track, through the 200
//    frames in order, a fresh Odometry at the start of each lap so that
//    tracking stays valid. The detector follows SlamOptions' rule
//    (ResolveDetector in slam_system.cc: DefaultDetectorFor(descriptor),
//    with "orb" replaced by "orb-grid"), 1000 features, SlamOptions'
//    default depth and odometry options, matcher threads 1. No depth-delay
//    compensation (a pointer to a pose: no measurable cost).
//  - BM_FrontEndStages/<descriptor>/stage:0|1: the same loop, timing only the
//    extraction (0) or only Odometry::Track (1).
//  - BM_OpenCvOrbDetectCompute: the baseline, cv::ORB::create(1000)->
//    detectAndCompute on the same frames converted to gray beforehand.
// cv::setNumThreads(1) for the whole run: one core. Per-iteration times are
// measured by hand (the Odometry reset is not timed; Time = their mean);
// counters: median_ms, p95_ms (wall, over the frames of the run), fps =
// 1000 / median_ms, cpu_median_ms (the thread's CPU time: what the frame
// costs one core even when the shared machine makes it wait), keypoints
// (mean), tracked (share of frames tracked); BM_FrontEnd adds extract_ms
// and track_ms (medians of its own stages). At the end the run prints a
// table of the per-frame medians over every repetition, wall and CPU, with
// the ratio front end / OpenCV ORB and the load average.
//
// Run: flock /tmp/lowvis-build.lock cmake --build build --target lowvis_slam_benchmark -j2 &&
//      build/bench/lowvis_slam_benchmark --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Front end only (the issue 18 speed target):
//      build/bench/lowvis_slam_benchmark --benchmark_filter='FrontEnd|OpenCvOrb'
//        --benchmark_repetitions=3 --benchmark_report_aggregates_only=true   (one line)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/rng.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/tum.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/features/learned/learned_descriptor.h"
#include "lowvis/slam/odometry.h"
#include "lowvis/slam/pose_graph.h"
#include "lowvis/slam/rgbd_frame.h"
#include "lowvis/slam/slam_system.h"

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

// ---------------------------------------------------------------------------
// The front end on real TUM frames.

constexpr const char* kSequence = "tum_fr1_rpy_part1";
constexpr int kFeatures = 1000;
constexpr int kLaps = 2;  // iterations of BM_FrontEnd = kLaps x the frames

struct Sequence {
  lowvis::PinholeCamera camera;
  std::vector<lowvis::slam::RgbdFrame> frames;  // BGR + depth, as RunSlam hands them over
  std::vector<cv::Mat> gray;                    // the same frames in gray (OpenCV ORB)
  std::string error;                            // why it is unavailable ("" = loaded)
};

const Sequence& LoadedSequence() {
  static const Sequence sequence = [] {
    Sequence s;
    const std::optional<std::string> dir = lowvis::FindDataset(kSequence);
    if (!dir) {
      s.error = std::string(kSequence) + " not found under " + lowvis::DataRoot() +
                " (set LOWVIS_DATA)";
      return s;
    }
    try {
      const lowvis::RgbdSequence seq = lowvis::OpenTumSequence(*dir);
      s.camera = seq.camera;
      for (const lowvis::RgbdFrameFiles& files : seq.frames) {
        lowvis::RgbdImages images = lowvis::LoadTumFrame(files);
        lowvis::slam::RgbdFrame f;
        f.timestamp = files.rgb_timestamp;
        f.depth_timestamp = files.depth_timestamp;
        cv::Mat gray;
        cv::cvtColor(images.bgr, gray, cv::COLOR_BGR2GRAY);
        f.image = std::move(images.bgr);
        f.depth_m = std::move(images.depth_m);
        s.frames.push_back(std::move(f));
        s.gray.push_back(gray);
      }
      if (s.frames.empty()) s.error = *dir + ": no associated frames";
    } catch (const std::exception& e) {
      s.error = e.what();
    }
    return s;
  }();
  return sequence;
}

// SlamSystem's detector rule (ResolveDetector in slam_system.cc).
std::string SlamDetectorFor(const std::string& descriptor) {
  const std::string d = lowvis::DefaultDetectorFor(descriptor);
  return d == "orb" ? "orb-grid" : d;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(std::lround(q * static_cast<double>(v.size() - 1)))];
}

// Per-frame times of every run of a benchmark (ms), over all repetitions,
// for the final report. Keys: "<kind>/<d>" with kind front_end, extract or
// track, and "opencv_orb"; a "cpu:" prefix for the thread CPU times.
std::map<std::string, std::vector<double>>& Samples() {
  static std::map<std::string, std::vector<double>> samples;
  return samples;
}

void AddSamples(const std::string& key, const std::vector<double>& ms) {
  std::vector<double>& v = Samples()[key];
  v.insert(v.end(), ms.begin(), ms.end());
}

// Wall time (steady clock) and this thread's CPU time, in ms. On a shared
// machine the CPU time is what one core costs; the wall time adds waiting.
struct Stamp {
  double wall_ms, cpu_ms;
  static Stamp Now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    const double cpu = 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
    const double wall = std::chrono::duration<double, std::milli>(
                            std::chrono::steady_clock::now().time_since_epoch())
                            .count();
    return {wall, cpu};
  }
};

void SetTimeCounters(benchmark::State& state, const std::vector<double>& wall_ms,
                     const std::vector<double>& cpu_ms) {
  const double median = Median(wall_ms);
  state.counters["median_ms"] = median;
  state.counters["p95_ms"] = Quantile(wall_ms, 0.95);
  state.counters["fps"] = median > 0 ? 1000.0 / median : 0;
  state.counters["cpu_median_ms"] = Median(cpu_ms);
}

// stage: -1 = extraction + tracking timed, 0 = extraction only, 1 = tracking only.
void RunFrontEnd(benchmark::State& state, const std::string& descriptor, int stage) {
  const Sequence& seq = LoadedSequence();
  if (!seq.error.empty()) {
    state.SkipWithError(("skipped: " + seq.error).c_str());
    return;
  }
  lowvis::slam::SlamOptions options;
  options.descriptor = descriptor;
  options.max_features = kFeatures;
  options.odometry.threads = 1;
  const std::string detector_name = SlamDetectorFor(descriptor);
  const auto detector = lowvis::CreateKeypointDetector(detector_name, options.max_features);
  const auto extractor = lowvis::CreateDescriptorExtractor(descriptor, detector_name);
  std::optional<lowvis::slam::Odometry> odometry;
  std::vector<double> wall_ms, cpu_ms, extract_ms, track_ms;
  double keypoints = 0;
  int tracked = 0;
  size_t i = 0;
  for (auto _ : state) {
    if (i % seq.frames.size() == 0) odometry.emplace(options.odometry, seq.camera, extractor->Norm());
    const lowvis::slam::RgbdFrame& frame = seq.frames[i % seq.frames.size()];
    const Stamp t0 = Stamp::Now();
    auto features = std::make_shared<const lowvis::slam::FrameFeatures>(lowvis::slam::ExtractFrameFeatures(
        frame, seq.camera, *detector, *extractor, options.depth));
    const Stamp t1 = Stamp::Now();
    const lowvis::slam::OdometryResult r = odometry->Track(features);
    const Stamp t2 = Stamp::Now();
    benchmark::DoNotOptimize(r);
    const Stamp& from = stage == 1 ? t1 : t0;
    const Stamp& to = stage == 0 ? t1 : t2;
    state.SetIterationTime((to.wall_ms - from.wall_ms) / 1000.0);
    wall_ms.push_back(to.wall_ms - from.wall_ms);
    cpu_ms.push_back(to.cpu_ms - from.cpu_ms);
    extract_ms.push_back(t1.wall_ms - t0.wall_ms);
    track_ms.push_back(t2.wall_ms - t1.wall_ms);
    keypoints += static_cast<double>(features->keypoints.size());
    tracked += r.tracked() ? 1 : 0;
    ++i;
  }
  SetTimeCounters(state, wall_ms, cpu_ms);
  if (stage < 0) {
    state.counters["extract_ms"] = Median(extract_ms);
    state.counters["track_ms"] = Median(track_ms);
  }
  state.counters["keypoints"] = i > 0 ? keypoints / static_cast<double>(i) : 0;
  state.counters["tracked"] = i > 0 ? static_cast<double>(tracked) / static_cast<double>(i) : 0;
  state.SetLabel(detector_name + "+" + extractor->Name());
  const std::string kind = stage < 0 ? "front_end/" : stage == 0 ? "extract/" : "track/";
  AddSamples(kind + descriptor, wall_ms);
  AddSamples("cpu:" + kind + descriptor, cpu_ms);
}

void BM_OpenCvOrbDetectCompute(benchmark::State& state) {
  const Sequence& seq = LoadedSequence();
  if (!seq.error.empty()) {
    state.SkipWithError(("skipped: " + seq.error).c_str());
    return;
  }
  const cv::Ptr<cv::ORB> orb = cv::ORB::create(kFeatures);
  std::vector<double> wall_ms, cpu_ms;
  double keypoints = 0;
  size_t i = 0;
  for (auto _ : state) {
    std::vector<cv::KeyPoint> kps;  // fresh outputs every frame
    cv::Mat descriptors;
    const Stamp t0 = Stamp::Now();
    orb->detectAndCompute(seq.gray[i % seq.gray.size()], cv::noArray(), kps, descriptors);
    const Stamp t1 = Stamp::Now();
    benchmark::DoNotOptimize(descriptors.data);
    state.SetIterationTime((t1.wall_ms - t0.wall_ms) / 1000.0);
    wall_ms.push_back(t1.wall_ms - t0.wall_ms);
    cpu_ms.push_back(t1.cpu_ms - t0.cpu_ms);
    keypoints += static_cast<double>(kps.size());
    ++i;
  }
  SetTimeCounters(state, wall_ms, cpu_ms);
  state.counters["keypoints"] = i > 0 ? keypoints / static_cast<double>(i) : 0;
  AddSamples("opencv_orb", wall_ms);
  AddSamples("cpu:opencv_orb", cpu_ms);
}

void RegisterFrontEndBenchmarks() {
  // Iterations: whole laps, so every run sees the same frames. The count comes
  // from the file lists alone (200 here; 200 when they cannot be read, and
  // then the benchmarks skip); the images load on first use.
  int frames = 200;
  if (const std::optional<std::string> dir = lowvis::FindDataset(kSequence)) {
    try {
      const size_t n = lowvis::OpenTumSequence(*dir).frames.size();
      if (n > 0) frames = static_cast<int>(n);
    } catch (const std::exception&) {
    }
  }
  for (const std::string descriptor : {"orb", "bad-256"}) {
    benchmark::RegisterBenchmark(("BM_FrontEnd/" + descriptor).c_str(),
                                 [descriptor](benchmark::State& s) { RunFrontEnd(s, descriptor, -1); })
        ->Iterations(kLaps * frames)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    for (int stage : {0, 1}) {
      benchmark::RegisterBenchmark(
          ("BM_FrontEndStages/" + descriptor + "/stage:" + std::to_string(stage)).c_str(),
          [descriptor, stage](benchmark::State& s) { RunFrontEnd(s, descriptor, stage); })
          ->Iterations(frames)
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond);
    }
  }
  benchmark::RegisterBenchmark("BM_OpenCvOrbDetectCompute", BM_OpenCvOrbDetectCompute)
      ->Iterations(kLaps * frames)
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond);
}

// Per-frame medians over every run and repetition, and front end / OpenCV ORB.
void PrintFrontEndReport() {
  const auto& samples = Samples();
  if (samples.empty()) return;
  const auto median_of = [&](const std::string& key) -> double {
    const auto it = samples.find(key);
    return it == samples.end() ? std::nan("") : Median(it->second);
  };
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) != 3) load[0] = load[1] = load[2] = std::nan("");
  std::printf("\nFront end on %s, 640x480, 1 thread, %d features: per-frame medians over every\n"
              "repetition, wall (steady clock) and thread CPU time, ms. Load average at the end:\n"
              "%.2f %.2f %.2f\n",
              kSequence, kFeatures, load[0], load[1], load[2]);
  std::printf("%-8s %-5s %10s %8s %9s %8s %11s %14s\n", "desc", "clock", "front_end", "fps",
              "extract", "track", "opencv_orb", "front_end/orb");
  const double orb = median_of("opencv_orb"), orb_cpu = median_of("cpu:opencv_orb");
  for (const std::string descriptor : {"orb", "bad-256"}) {
    for (const std::string clock : {"wall", "cpu"}) {
      const std::string p = clock == "cpu" ? "cpu:" : "";
      const double fe = median_of(p + "front_end/" + descriptor);
      if (std::isnan(fe)) continue;
      const double o = clock == "cpu" ? orb_cpu : orb;
      std::printf("%-8s %-5s %10.2f %8.1f %9.2f %8.2f %11.2f %14.2f\n", descriptor.c_str(),
                  clock.c_str(), fe, 1000.0 / fe, median_of(p + "extract/" + descriptor),
                  median_of(p + "track/" + descriptor), o, fe / o);
    }
  }
  if (!std::isnan(orb)) {
    std::printf("OpenCV ORB detectAndCompute alone: %.2f ms wall = %.1f fps, %.2f ms CPU (%zu frames)\n",
                orb, 1000.0 / orb, orb_cpu, samples.at("opencv_orb").size());
  }
  std::printf("(extract, track: BM_FrontEndStages, each stage timed alone; nan = not run)\n");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core: OpenCV's pool off; the matcher runs 1 thread
  lowvis::RegisterLearnedDescriptors();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RegisterFrontEndBenchmarks();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  PrintFrontEndReport();
  return 0;
}
