// Paired A/B timing of two versions of ELSED in one process: this tree's
// lowvis_lines against an older revision compiled into namespace lowvis_old
// (see scripts/elsed_ab.sh, which builds it). Per image, both detectors run
// in alternating order and each keeps its fastest thread-CPU time over the
// repetitions, so the drift in the VM's speed, which moves unpaired runs
// by 10-40 %, hits both sides alike.
// Usage: elsed_ab JUMPS(0|1) REPS IMAGE...
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "lowvis/lines/elsed.h"
#include "segment_hash.h"

// From elsed_ab_old.cc, compiled with -Dlowvis=lowvis_old.
void* OldElsedCreate(bool jumps);
size_t OldElsedDetect(void* handle, const cv::Mat& image);
void OldElsedDestroy(void* handle);
uint64_t OldElsedHash(void* handle);

namespace {
double ThreadMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: elsed_ab JUMPS(0|1) REPS IMAGE...\n");
    return 2;
  }
  const bool jumps = argv[1][0] == '1';
  const int reps = std::max(1, std::atoi(argv[2]));
  std::vector<cv::Mat> images;
  for (int i = 3; i < argc; ++i) {
    cv::Mat m = cv::imread(argv[i], cv::IMREAD_GRAYSCALE);
    if (m.empty()) {
      std::fprintf(stderr, "cannot read %s\n", argv[i]);
      return 1;
    }
    images.push_back(m);
  }
  auto fresh = lowvis::CreateElsed(jumps ? lowvis::ElsedOptions() : lowvis::ElsedNoJumpsOptions());
  void* old = OldElsedCreate(jumps);
  lowvis::Segments segments;
  std::vector<double> ratio;
  double sum_old = 0, sum_new = 0;
  size_t count_old = 0, count_new = 0;
  int differing = 0;  // images whose segments differ (bit for bit)
  for (int round = 0; round < 3; ++round) {
    for (const cv::Mat& m : images) {
      double t_old = 1e30, t_new = 1e30;
      for (int r = 0; r < reps; ++r) {
        for (int side = 0; side < 2; ++side) {
          const bool run_old = (side == 0) == (r % 2 == 0);
          const double t0 = ThreadMs();
          if (run_old) {
            count_old += OldElsedDetect(old, m);
            t_old = std::min(t_old, ThreadMs() - t0);
          } else {
            fresh->Detect(m, &segments);
            count_new += segments.size();
            t_new = std::min(t_new, ThreadMs() - t0);
          }
        }
      }
      if (round == 0 && OldElsedHash(old) != HashSegments(segments)) ++differing;
      ratio.push_back(t_new / t_old);
      sum_old += t_old;
      sum_new += t_new;
    }
  }
  OldElsedDestroy(old);
  std::sort(ratio.begin(), ratio.end());
  const double n = static_cast<double>(ratio.size());
  std::printf(
      "%s: old %.3f ms, new %.3f ms per image (fastest of %d, thread CPU time); new/old: total %.3f, "
      "per-image median %.3f [quartiles %.3f-%.3f]; segments old %zu new %zu%s; %s\n",
      jumps ? "elsed" : "elsed-nj",
      sum_old / n,
      sum_new / n,
      reps,
      sum_new / sum_old,
      ratio[ratio.size() / 2],
      ratio[ratio.size() / 4],
      ratio[ratio.size() * 3 / 4],
      count_old,
      count_new,
      count_old == count_new ? "" : " (DIFFERENT)",
      differing == 0 ? "every segment identical (bit for bit)"
                     : ("segments differ on " + std::to_string(differing) + " images").c_str());
  return 0;
}
