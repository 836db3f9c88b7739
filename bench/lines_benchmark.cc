// Google Benchmark of ELSED's kernels against OpenCV's LSD on one 640x480
// image (YorkUrban P1020177 from $LOWVIS_DATA, else opencv-doc building.jpg
// resized). Run: build/bench/lowvis_lines_benchmark
#include <benchmark/benchmark.h>

#include <filesystem>
#include <iostream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_image.h"
#include "lowvis/baselines/line_baselines.h"
#include "lowvis/eval/data.h"
#include "lowvis/lines/elsed.h"
#include "lowvis/lines/internal/elsed_kernels.h"

namespace {

using lowvis::bench::TestImage;

void BM_GaussianBlur5x5(benchmark::State& state) {
  cv::Mat out;
  for (auto _ : state) {
    cv::GaussianBlur(TestImage(), out, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_GaussianBlur5x5)->Unit(benchmark::kMicrosecond);

void BM_SobelGradients(benchmark::State& state) {
  cv::Mat blurred;
  cv::GaussianBlur(TestImage(), blurred, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE);
  lowvis::internal::GradientPlanes planes;
  for (auto _ : state) {
    lowvis::internal::ComputeGradients(blurred, 30, &planes);
    benchmark::DoNotOptimize(planes.g.data());
  }
}
BENCHMARK(BM_SobelGradients)->Unit(benchmark::kMicrosecond);

// ELSED's default path: the 5x5 blur and the gradients fused in one pass
// (compare with BM_GaussianBlur5x5 + BM_SobelGradients).
void BM_FusedBlurGradients(benchmark::State& state) {
  lowvis::internal::GradientPlanes planes;
  lowvis::internal::BlurRows scratch;
  for (auto _ : state) {
    lowvis::internal::ComputeBlurredGradients(TestImage(), 30, &scratch, &planes);
    benchmark::DoNotOptimize(planes.g.data());
  }
}
BENCHMARK(BM_FusedBlurGradients)->Unit(benchmark::kMicrosecond);

void BM_OpenCvSobelPair(benchmark::State& state) {
  cv::Mat blurred, dx, dy;
  cv::GaussianBlur(TestImage(), blurred, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE);
  for (auto _ : state) {
    cv::Sobel(blurred, dx, CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
    cv::Sobel(blurred, dy, CV_16S, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
    benchmark::DoNotOptimize(dy.data);
  }
}
BENCHMARK(BM_OpenCvSobelPair)->Unit(benchmark::kMicrosecond);

void BM_Anchors(benchmark::State& state) {
  cv::Mat blurred;
  cv::GaussianBlur(TestImage(), blurred, cv::Size(5, 5), 1.0, 1.0, cv::BORDER_REPLICATE);
  lowvis::internal::GradientPlanes planes;
  lowvis::internal::ComputeGradients(blurred, 30, &planes);
  std::vector<int32_t> anchors;
  std::vector<uint8_t> flags;
  for (auto _ : state) {
    anchors.clear();
    lowvis::internal::FindAnchors(planes, 8, 2, &flags, &anchors);
    benchmark::DoNotOptimize(anchors.data());
  }
  state.counters["anchors"] = static_cast<double>(anchors.size());
}
BENCHMARK(BM_Anchors)->Unit(benchmark::kMicrosecond);

// The anchors of the benchmark image (ELSED's default blur, gradients, scan).
std::vector<int32_t> DefaultAnchors(lowvis::internal::GradientPlanes* planes) {
  lowvis::internal::BlurRows scratch;
  lowvis::internal::ComputeBlurredGradients(TestImage(), 30, &scratch, planes);
  std::vector<int32_t> anchors;
  std::vector<uint8_t> flags;
  lowvis::internal::FindAnchors(*planes, 8, 2, &flags, &anchors);
  return anchors;
}

// One stage of the anchor ordering on the benchmark image's anchors:
// "order" is the whole drawing order of every anchor (the detector ranks only
// the anchors still undrawn when their gradient bucket's turn comes, so it
// pays "buckets" plus part of the ranking); "buckets" the grouping by
// gradient alone.
void BM_AnchorStage(benchmark::State& state,
                    void (*stage)(const lowvis::internal::GradientPlanes&,
                                  lowvis::internal::AnchorSortBuffers*,
                                  std::vector<int32_t>*)) {
  lowvis::internal::GradientPlanes planes;
  const std::vector<int32_t> anchors = DefaultAnchors(&planes);
  lowvis::internal::AnchorSortBuffers buffers;
  std::vector<int32_t> work;
  for (auto _ : state) {
    work = anchors;
    stage(planes, &buffers, &work);
    benchmark::DoNotOptimize(work.data());
  }
  state.counters["anchors"] = static_cast<double>(anchors.size());
}
BENCHMARK_CAPTURE(BM_AnchorStage, Order, &lowvis::internal::SortAnchors)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_AnchorStage, Buckets, &lowvis::internal::BucketAnchors)->Unit(benchmark::kMicrosecond);

// Full detection; drawing + validation = this minus the three kernels above.
void BM_ElsedDetect(benchmark::State& state) {
  auto detector =
      lowvis::CreateElsed(state.range(0) ? lowvis::ElsedOptions() : lowvis::ElsedNoJumpsOptions());
  lowvis::Segments segments;
  for (auto _ : state) {
    detector->Detect(TestImage(), &segments);
    benchmark::DoNotOptimize(segments.data());
  }
  state.counters["segments"] = static_cast<double>(segments.size());
}
BENCHMARK(BM_ElsedDetect)->Arg(1)->Arg(0)->ArgName("jumps")->Unit(benchmark::kMillisecond);

void BM_OpenCvLsd(benchmark::State& state) {
  auto detector = lowvis::CreateOpenCvLsd();
  lowvis::Segments segments;
  for (auto _ : state) {
    detector->Detect(TestImage(), &segments);
    benchmark::DoNotOptimize(segments.data());
  }
  state.counters["segments"] = static_cast<double>(segments.size());
}
BENCHMARK(BM_OpenCvLsd)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  benchmark::Initialize(&argc, argv);
  std::cout << "Reproduce: build/bench/lowvis_lines_benchmark --benchmark_repetitions=5 "
               "--benchmark_report_aggregates_only=true\n";
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
