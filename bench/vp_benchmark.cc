// Google Benchmark of the full-line and vanishing-point stages on one 640x480
// image (YorkUrban P1020177 from $LOWVIS_DATA, else opencv-doc building.jpg
// resized): ELSED alone, ELSED+FSG, ELSED+FSG+VP (calibrated with the
// YorkUrban intrinsics, and uncalibrated), and each stage alone. One thread.
// After the Google Benchmark tables it prints the medians of its own timing
// loop and the ratio (FSG + VP) / ELSED, the speed target (<= 0.6).
// Run: build/bench/lowvis_vp_benchmark
#include <time.h>

#include <iostream>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_image.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/data.h"
#include "lowvis/lines/elsed.h"
#include "lowvis/vp/fsg.h"
#include "lowvis/vp/vanishing_points.h"

namespace {

using lowvis::FsgGrouper;
using lowvis::FsgResult;
using lowvis::PinholeCamera;
using lowvis::Segments;
using lowvis::VpEstimator;
using lowvis::VpResult;

// YorkUrban's camera (text_export/camera.txt).
const PinholeCamera kCamera{674.917975, 674.917975, 306.551305, 250.454245};

using lowvis::bench::TestImage;

// Meaningful FSG lines (the noise singletons dropped), as `lowvis vp` uses them.
void Lines(const FsgResult& grouped, Segments* lines) {
  lines->clear();
  for (int i = 0; i < grouped.size(); ++i) {
    if (!grouped.noise[i]) lines->push_back(grouped.lines[i]);
  }
}

struct Pipeline {
  std::unique_ptr<lowvis::ElsedDetector> elsed = lowvis::CreateElsed();
  FsgGrouper grouper;
  VpEstimator estimator;
  Segments segments, lines;
  FsgResult grouped;
  VpResult vp;

  void Detect() { elsed->Detect(TestImage(), &segments); }
  void Group() {
    grouper.Group(segments, TestImage().size(), &grouped);
    Lines(grouped, &lines);
  }
  void Calibrated() { estimator.EstimateCalibrated(segments, TestImage().size(), kCamera, &vp, &lines); }
  void Uncalibrated() { estimator.EstimateUncalibrated(segments, TestImage().size(), &vp, &lines); }
};

void BM_Elsed(benchmark::State& state) {
  Pipeline p;
  for (auto _ : state) {
    p.Detect();
    benchmark::DoNotOptimize(p.segments.data());
  }
  state.counters["segments"] = static_cast<double>(p.segments.size());
}
BENCHMARK(BM_Elsed)->Unit(benchmark::kMicrosecond);

void BM_ElsedFsg(benchmark::State& state) {
  Pipeline p;
  for (auto _ : state) {
    p.Detect();
    p.Group();
    benchmark::DoNotOptimize(p.lines.data());
  }
  state.counters["lines"] = static_cast<double>(p.lines.size());
}
BENCHMARK(BM_ElsedFsg)->Unit(benchmark::kMicrosecond);

void BM_ElsedFsgVpCalibrated(benchmark::State& state) {
  Pipeline p;
  for (auto _ : state) {
    p.Detect();
    p.Group();
    p.Calibrated();
    benchmark::DoNotOptimize(p.vp.vps.data());
  }
}
BENCHMARK(BM_ElsedFsgVpCalibrated)->Unit(benchmark::kMicrosecond);

void BM_ElsedFsgVpUncalibrated(benchmark::State& state) {
  Pipeline p;
  for (auto _ : state) {
    p.Detect();
    p.Group();
    p.Uncalibrated();
    benchmark::DoNotOptimize(p.vp.vps.data());
  }
}
BENCHMARK(BM_ElsedFsgVpUncalibrated)->Unit(benchmark::kMicrosecond);

void BM_FsgOnly(benchmark::State& state) {
  Pipeline p;
  p.Detect();
  for (auto _ : state) {
    p.Group();
    benchmark::DoNotOptimize(p.lines.data());
  }
}
BENCHMARK(BM_FsgOnly)->Unit(benchmark::kMicrosecond);

void BM_VpCalibratedOnly(benchmark::State& state) {
  Pipeline p;
  p.Detect();
  p.Group();
  for (auto _ : state) {
    p.Calibrated();
    benchmark::DoNotOptimize(p.vp.vps.data());
  }
}
BENCHMARK(BM_VpCalibratedOnly)->Unit(benchmark::kMicrosecond);

void BM_VpUncalibratedOnly(benchmark::State& state) {
  Pipeline p;
  p.Detect();
  p.Group();
  for (auto _ : state) {
    p.Uncalibrated();
    benchmark::DoNotOptimize(p.vp.vps.data());
  }
}
BENCHMARK(BM_VpUncalibratedOnly)->Unit(benchmark::kMicrosecond);

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Median thread CPU time of `reps` calls of fn (after 10 warm-up calls): CPU
// time, so that other load on the machine does not skew the ratio.
template <typename F>
double MedianMs(int reps, F fn) {
  for (int i = 0; i < 10; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < reps; ++i) {
    const double t0 = ThreadCpuMs();
    fn();
    ms.push_back(ThreadCpuMs() - t0);
  }
  return lowvis::Summarize(ms).median;
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  Pipeline p;
  constexpr int kReps = 300;
  const double elsed = MedianMs(kReps, [&] { p.Detect(); });
  const double fsg = MedianMs(kReps, [&] { p.Group(); });
  const double cal = MedianMs(kReps, [&] { p.Calibrated(); });
  const double uncal = MedianMs(kReps, [&] { p.Uncalibrated(); });
  std::cout << "\nMedian thread CPU time of " << kReps << " runs, one thread, " << TestImage().cols << "x"
            << TestImage().rows << " (" << p.segments.size() << " segments, " << p.lines.size()
            << " FSG lines):\n"
            << "  ELSED " << elsed << " ms, FSG " << fsg << " ms, VP calibrated " << cal
            << " ms, VP uncalibrated " << uncal << " ms\n"
            << "  (FSG + VP calibrated) / ELSED = " << (fsg + cal) / elsed
            << "; (FSG + VP uncalibrated) / ELSED = " << (fsg + uncal) / elsed
            << " (target <= 0.6)\n"
            << "Reproduce: build/bench/lowvis_vp_benchmark\n";
  return 0;
}
