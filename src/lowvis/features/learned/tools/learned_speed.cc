// Description time of our learned descriptors vs OpenCV's ORB and SIFT
// descriptors on the same 2000 ORB keypoints, one thread, median of repeats.
// Usage: lowvis_learned_speed IMAGE [TABLE_DIR]  (tables: compiled-in ones, or
// random ones when not compiled in, which time the same code).
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/rng.h"
#include "lowvis/core/timer.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/features/learned/learned_descriptor.h"

using namespace lowvis;

static int g_threads = 1;

// CPU time of the calling thread in ms (robust to other load on the machine;
// single-thread runs only).
static double ThreadMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

static double Median(const DescriptorExtractor& ex,
                     const cv::Mat& img,
                     const std::vector<cv::KeyPoint>& kps,
                     int reps,
                     bool wall = false) {
  std::vector<double> t;
  for (int r = 0; r < reps + 1; ++r) {
    std::vector<cv::KeyPoint> k = kps;
    cv::Mat d;
    Timer timer;
    const double c0 = ThreadMs();
    ex.Compute(img, &k, &d);
    if (r > 0) t.push_back(g_threads == 1 && !wall ? ThreadMs() - c0 : timer.ElapsedMs());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Interleaved scaling of a call at 1 thread against `threads` threads: each
// timed call right after an untimed call of the same kind (steady state),
// wall time, medians of 2 * reps; *best: the same ratio of the fastest calls
// (noise on a shared host only slows calls down, so the fastest of many is the
// least disturbed estimate of each side).
template <class Call>
static double InterleavedScaling(
    const Call& call, int threads, int reps, double* ms1, double* msn, double* best = nullptr) {
  std::vector<double> t1, tn;
  for (int r = 0; r < 2 * reps + 1; ++r) {
    for (int side = 0; side < 2; ++side) {
      const int t = side == 0 ? 1 : threads;
      call(t);
      Timer timer;
      call(t);
      if (r > 0) (side == 0 ? t1 : tn).push_back(timer.ElapsedMs());
    }
  }
  std::sort(t1.begin(), t1.end());
  std::sort(tn.begin(), tn.end());
  *ms1 = t1[t1.size() / 2];
  *msn = tn[tn.size() / 2];
  if (best != nullptr) *best = t1.front() / tn.front();
  return *ms1 / *msn;
}

// Control workloads: perfectly parallel work (`parts` equal parts, no shared
// data, no serial part) run through the same pool with the same protocol, so
// their scaling is what this host gives two threads at that moment. "chain":
// one dependent integer multiply chain (latency-bound: it scales 2x even on
// two hyperthreads of one core); "mul": eight independent chains, which keep
// the core's multiplier busy every cycle (2x on two cores, about 1x on two
// hyperthreads of one core); "l2": sums over a private 256 KiB buffer per
// part (cache-resident loads, like the descriptors' image reads; hyperthreads
// share the cache's bandwidth).
static void ControlRows(int threads, int reps) {
  const int parts = threads;
  std::vector<std::vector<uint32_t>> buffers(static_cast<size_t>(parts),
                                             std::vector<uint32_t>(size_t{64} * 1024));
  for (size_t p = 0; p < buffers.size(); ++p) {
    for (size_t i = 0; i < buffers[p].size(); ++i) buffers[p][i] = static_cast<uint32_t>(i * 2654435761u + p);
  }
  std::vector<uint64_t> sink(static_cast<size_t>(parts));
  auto chain = [&](int t) {
    ParallelFor(0, parts, t, [&](int p) {
      uint64_t x = static_cast<uint64_t>(p) + 1;
      for (int k = 0; k < 2000000 / parts; ++k) x = x * 6364136223846793005ULL + 1442695040888963407ULL;
      sink[static_cast<size_t>(p)] = x;
    });
  };
  auto mul = [&](int t) {
    ParallelFor(0, parts, t, [&](int p) {
      uint64_t x[8];
      for (int j = 0; j < 8; ++j) x[j] = static_cast<uint64_t>(p * 8 + j) + 1;
      for (int k = 0; k < 500000 / parts; ++k) {
        for (uint64_t& v : x) v = v * 6364136223846793005ULL + 1442695040888963407ULL;
      }
      uint64_t sum = 0;
      for (const uint64_t v : x) sum ^= v;
      sink[static_cast<size_t>(p)] = sum;
    });
  };
  auto l2 = [&](int t) {
    ParallelFor(0, parts, t, [&](int p) {
      uint64_t sum = 0;
      const std::vector<uint32_t>& b = buffers[static_cast<size_t>(p)];
      for (int pass = 0; pass < 48 / parts; ++pass) {
        for (const uint32_t v : b) sum += v;
      }
      sink[static_cast<size_t>(p)] = sum;
    });
  };
  double c1, cn, m1, mn, l1, ln;
  const double sc = InterleavedScaling(chain, threads, reps, &c1, &cn);
  const double sm = InterleavedScaling(mul, threads, reps, &m1, &mn);
  const double sl = InterleavedScaling(l2, threads, reps, &l1, &ln);
  std::printf(
      "control, perfectly parallel (what this host gives %d threads now): chain %.2f -> %.2f ms, %.2fx; "
      "mul %.2f -> %.2f ms, %.2fx; l2 %.2f -> %.2f ms, %.2fx\n",
      threads,
      c1,
      cn,
      sc,
      m1,
      mn,
      sm,
      l1,
      ln,
      sl);
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: lowvis_learned_speed IMAGE [WIDTH HEIGHT] [THREADS]\n";
    return 2;
  }
  cv::setNumThreads(1);
  cv::Mat img = ToGray8(ReadImage(argv[1]), "image");
  if (argc >= 4) cv::resize(img, img, cv::Size(std::atoi(argv[2]), std::atoi(argv[3])));
  const int threads = argc >= 5 ? std::atoi(argv[4]) : 1;
  g_threads = threads;
  std::vector<cv::KeyPoint> kps;
  CreateKeypointDetector("orb", 2000)->Detect(img, &kps);
  const int reps = 15;
  const double orb = Median(*CreateDescriptorExtractor("orb"), img, kps, reps);
  const double sift = Median(*CreateDescriptorExtractor("sift"), img, kps, 5);
  std::printf("%dx%d, %zu ORB keypoints, %d thread(s), %s\nopencv orb  %.2f ms\nopencv sift %.2f ms\n",
              img.cols,
              img.rows,
              kps.size(),
              threads,
              threads == 1 ? "thread CPU time" : "wall time",
              orb,
              sift);
  if (threads > 1) ControlRows(threads, reps);
  for (const std::string& name : LearnedDescriptorNames()) {
    std::unique_ptr<DescriptorExtractor> ex;
    LearnedDescriptorOptions o;
    o.threads = threads;
    if (HasEmbeddedTable(name)) {
      ex = CreateLearnedDescriptor(name, o);
    } else {
      Rng rng(1);
      const int bits = name.find("512") != std::string::npos ? 512 : 256;
      if (name.rfind("hashsift", 0) == 0) {
        HashSiftTable t;
        t.name = name;
        t.bits = bits;
        for (int k = 0; k < bits * 129; ++k) t.weights.push_back(static_cast<float>(rng.Normal(0, 1)));
        ex = std::make_unique<HashSiftExtractor>(t, o);
      } else {
        BoxTable t;
        t.name = name;
        t.kind = "bad";
        t.bits = bits;
        while (static_cast<int>(t.features.size()) < bits) {
          BoxFeature f;
          f.r = rng.UniformInt(1, 7);
          f.x1 = rng.UniformInt(f.r, 31 - f.r);
          f.y1 = rng.UniformInt(f.r, 31 - f.r);
          f.x2 = rng.UniformInt(f.r, 31 - f.r);
          f.y2 = rng.UniformInt(f.r, 31 - f.r);
          t.features.push_back(f);
        }
        ex = std::make_unique<BoxDescriptorExtractor>(t, o);
      }
    }
    const double ms = Median(*ex, img, kps, reps);
    const bool hs = name.rfind("hashsift", 0) == 0;
    std::string scaling;
    if (threads > 1) {
      // Scaling within one call: wall time of the same extractor at 1 thread
      // over its wall time at `threads` threads.
      LearnedDescriptorOptions o1;
      o1.threads = 1;
      std::unique_ptr<DescriptorExtractor> one;
      if (const auto* b = dynamic_cast<const BoxDescriptorExtractor*>(ex.get())) {
        one = std::make_unique<BoxDescriptorExtractor>(b->table(), o1);
      } else {
        one = std::make_unique<HashSiftExtractor>(dynamic_cast<const HashSiftExtractor&>(*ex).table(), o1);
      }
      auto call = [&](int t) {
        const DescriptorExtractor& e = t == 1 ? *one : *ex;
        std::vector<cv::KeyPoint> k = kps;
        cv::Mat d;
        e.Compute(img, &k, &d);
      };
      double ms1 = 0, msn = 0, best = 0;
      const double scaled = InterleavedScaling(call, threads, reps, &ms1, &msn, &best);
      char buf[160];
      std::snprintf(
          buf,
          sizeof(buf),
          "  interleaved: %d threads %.2f ms, 1 thread %.2f ms, scaling %.2fx (fastest calls %.2fx)",
          threads,
          msn,
          ms1,
          scaled,
          best);
      scaling = buf;
    }
    std::printf("%-13s %.2f ms  (%.2fx %s)%s%s\n",
                name.c_str(),
                ms,
                ms / (hs ? sift : orb),
                hs ? "sift" : "orb",
                scaling.c_str(),
                HasEmbeddedTable(name) ? "" : "  [random table]");
  }
  return 0;
}
