// lowvis bench match: Hamming kNN (k = 2) of 2000 x 2000 descriptors, 256 and
// 512 bits, real (ORB on YorkUrban) and random, our kernels against
// cv::BFMatcher(NORM_HAMMING).knnMatch, with an identity check.
#include <time.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/cpu.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/yorkurban.h"
#include "lowvis/match/matcher.h"

namespace lowvis::cli {
namespace {

constexpr int kRows = 2000;  // queries and train rows
constexpr int kK = 2;

struct BenchMatchArgs {
  std::string data;
  int threads = 0;
  int reps = 11;
  std::string json;
  bool force = false;
};

using Knn = std::vector<std::vector<cv::DMatch>>;

// CPU time of the whole process (all threads) in ms: unlike wall time it does
// not grow when other processes take the cores, so the 1-thread speed-up
// stays meaningful on a busy machine.
double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// One descriptor set: 2000 queries and 2000 train rows.
struct DescriptorSet {
  int bits = 0;
  std::string data;  // "orb" or "random"
  cv::Mat query, train;
};

// ORB descriptors of the YorkUrban images in name order: the first 2000 rows
// (from the first images) are the queries, the next 2000 (from the following
// images) the train set. 512 bits: each keypoint's 256-bit ORB descriptor
// followed by the ORB descriptor of the same keypoint with its angle turned
// by 90 degrees (512 binary tests of the same patch).
std::vector<DescriptorSet> OrbSets(const YorkUrbanDataset& dataset) {
  cv::Ptr<cv::ORB> orb = cv::ORB::create(kRows);
  cv::Mat all256, all512;
  for (const YorkUrbanImage& im : dataset.images) {
    if (all256.rows >= 2 * kRows) break;
    const cv::Mat gray = ToGray8(ReadImage(im.image_path, cv::IMREAD_GRAYSCALE), im.image_path);
    std::vector<cv::KeyPoint> kp;
    cv::Mat d1;
    orb->detectAndCompute(gray, cv::noArray(), kp, d1);
    if (d1.empty()) continue;
    std::vector<cv::KeyPoint> turned = kp;
    for (cv::KeyPoint& k : turned) k.angle = k.angle + 90.f >= 360.f ? k.angle - 270.f : k.angle + 90.f;
    cv::Mat d2;
    orb->compute(gray, turned, d2);
    if (d2.rows != d1.rows || turned.size() != kp.size()) {
      throw std::runtime_error(im.image_path + ": ORB kept " + std::to_string(d2.rows) + " of " +
                               std::to_string(d1.rows) + " turned keypoints");
    }
    cv::Mat d512;
    cv::hconcat(d1, d2, d512);
    all256.push_back(d1);
    all512.push_back(d512);
  }
  if (all256.rows < 2 * kRows) {
    throw std::runtime_error(dataset.root + ": only " + std::to_string(all256.rows) +
                             " ORB descriptors, need " + std::to_string(2 * kRows));
  }
  return {{256, "orb", all256.rowRange(0, kRows).clone(), all256.rowRange(kRows, 2 * kRows).clone()},
          {512, "orb", all512.rowRange(0, kRows).clone(), all512.rowRange(kRows, 2 * kRows).clone()}};
}

DescriptorSet RandomSet(int bits, uint64_t seed) {
  DescriptorSet s;
  s.bits = bits;
  s.data = "random";
  s.query.create(kRows, bits / 8, CV_8UC1);
  s.train.create(kRows, bits / 8, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(s.query, cv::RNG::UNIFORM, 0, 256);
  rng.fill(s.train, cv::RNG::UNIFORM, 0, 256);
  return s;
}

// Same trainIdx and distance for every neighbour of every query.
bool Identical(const Knn& a, const Knn& b) {
  if (a.size() != b.size()) return false;
  for (size_t q = 0; q < a.size(); ++q) {
    if (a[q].size() != b[q].size()) return false;
    for (size_t j = 0; j < a[q].size(); ++j) {
      if (a[q][j].trainIdx != b[q][j].trainIdx || a[q][j].distance != b[q][j].distance ||
          a[q][j].queryIdx != b[q][j].queryIdx) {
        return false;
      }
    }
  }
  return true;
}

struct Row {
  int bits = 0;
  std::string data;
  int threads = 0;
  HammingKernel kernel = HammingKernel::kAuto;
  SampleStats ours, opencv;          // wall time
  SampleStats ours_cpu, opencv_cpu;  // process CPU time
  bool identical = false;
  double scaling = 0;  // ours at 1 thread / ours at this thread count
};

// The 1-minute load average (Linux), or "n/a": timings on a loaded 2-core
// machine are not comparable, so the report records it.
std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string first;
  if (!(in >> first)) return "n/a";
  return first;
}

double NsPerPair(double ms) { return ms * 1e6 / (static_cast<double>(kRows) * kRows); }

int RunBenchMatch(const BenchMatchArgs& args) {
  if (args.reps < 1) throw UsageError("--reps: expected >= 1, got " + std::to_string(args.reps));
  if (args.threads < 0) {
    throw UsageError("--threads: expected >= 0, got " + std::to_string(args.threads));
  }
  // Refuse an existing output before minutes of work (WriteJsonOutput checks again).
  if (!args.json.empty() && args.json != "-" && !args.force && std::filesystem::exists(args.json)) {
    throw IoError(args.json, "exists; refusing to overwrite it (pass --force to replace it)");
  }
  StdoutToStderr to_stderr(args.json == "-");
  const std::string york = RequireDataset("yorkurban", args.data);
  const YorkUrbanDataset dataset = LoadYorkUrban(york);
  std::vector<DescriptorSet> sets = OrbSets(dataset);
  sets.push_back(RandomSet(256, 1));
  sets.push_back(RandomSet(512, 2));
  std::stable_sort(sets.begin(), sets.end(),
                   [](const DescriptorSet& a, const DescriptorSet& b) { return a.bits < b.bits; });

  const std::string load_start = LoadAverage();
  const HammingKernel default_kernel = DefaultHammingKernel();
  const std::vector<HammingKernel> kernels = AvailableHammingKernels();
  const int all = ResolveThreads(args.threads);
  std::vector<int> thread_counts = {1};
  if (all > 1) thread_counts.push_back(all);

  std::vector<Row> rows;
  for (const DescriptorSet& set : sets) {
    for (const int threads : thread_counts) {
      std::cerr << "bench match: " << set.bits << " bits " << set.data << " threads=" << threads
                << "\n";
      // OpenCV's BFMatcher gets the same number of threads (its batchDistance
      // runs a parallel_for_ over query rows).
      cv::setNumThreads(threads);
      cv::BFMatcher matcher(cv::NORM_HAMMING);
      Knn reference;
      matcher.knnMatch(set.query, set.train, reference, kK);  // warm-up and reference
      std::vector<Row> group;
      for (const HammingKernel kernel : kernels) {
        Row r;
        r.bits = set.bits;
        r.data = set.data;
        r.threads = threads;
        r.kernel = kernel;
        Knn ours;
        KnnMatchHamming(set.query, set.train, kK, threads, kernel, &ours);  // warm-up
        r.identical = Identical(ours, reference);
        group.push_back(r);
      }
      // Interleaved repetitions, a fresh output each time for both sides.
      // Each timed call follows an untimed call of the same method, so that
      // both time the steady state of back-to-back calls: on this VM a
      // worker thread left idle for a millisecond can take milliseconds to
      // be scheduled again, which would otherwise decide the 2-thread rows.
      std::vector<double> cv_ms, cv_cpu;
      std::vector<std::vector<double>> ours_ms(kernels.size()), ours_cpu(kernels.size());
      for (int rep = 0; rep < args.reps; ++rep) {
        {
          Knn out;
          matcher.knnMatch(set.query, set.train, out, kK);
          out.clear();
          const double cpu0 = ProcessCpuMs();
          Timer timer;
          matcher.knnMatch(set.query, set.train, out, kK);
          cv_ms.push_back(timer.ElapsedMs());
          cv_cpu.push_back(ProcessCpuMs() - cpu0);
        }
        for (size_t i = 0; i < kernels.size(); ++i) {
          Knn out;
          KnnMatchHamming(set.query, set.train, kK, threads, kernels[i], &out);
          out.clear();
          const double cpu0 = ProcessCpuMs();
          Timer timer;
          KnnMatchHamming(set.query, set.train, kK, threads, kernels[i], &out);
          ours_ms[i].push_back(timer.ElapsedMs());
          ours_cpu[i].push_back(ProcessCpuMs() - cpu0);
        }
      }
      const SampleStats cv_stats = Summarize(cv_ms), cv_cpu_stats = Summarize(cv_cpu);
      for (size_t i = 0; i < kernels.size(); ++i) {
        group[i].ours = Summarize(ours_ms[i]);
        group[i].opencv = cv_stats;
        group[i].ours_cpu = Summarize(ours_cpu[i]);
        group[i].opencv_cpu = cv_cpu_stats;
      }
      rows.insert(rows.end(), group.begin(), group.end());
    }
  }
  cv::setNumThreads(1);
  const std::string load_end = LoadAverage();
  for (Row& r : rows) {
    for (const Row& base : rows) {
      if (base.threads == 1 && base.bits == r.bits && base.data == r.data && base.kernel == r.kernel) {
        r.scaling = r.ours.median > 0 ? base.ours.median / r.ours.median : 0;
      }
    }
  }

  const std::vector<std::string> header = {"bits", "data", "threads", "kernel", "ours ms",
                                           "OpenCV ms", "speed-up", "ours ns/pair",
                                           "OpenCV ns/pair", "scaling", "CPU-time speed-up",
                                           "identical"};
  MarkdownTable main_table(header), kernel_table(header);
  nlohmann::json results = nlohmann::json::array(), kernel_results = nlohmann::json::array();
  bool all_identical = true;
  for (const Row& r : rows) {
    const double ratio = r.ours.median > 0 ? r.opencv.median / r.ours.median : 0;
    const double cpu_ratio = r.ours_cpu.median > 0 ? r.opencv_cpu.median / r.ours_cpu.median : 0;
    const std::vector<std::string> cells = {
        std::to_string(r.bits), r.data, std::to_string(r.threads), HammingKernelName(r.kernel),
        FormatDouble(r.ours.median, 3), FormatDouble(r.opencv.median, 2),
        FormatDouble(ratio, 1) + "x", FormatDouble(NsPerPair(r.ours.median), 3),
        FormatDouble(NsPerPair(r.opencv.median), 2), FormatDouble(r.scaling, 2) + "x",
        FormatDouble(cpu_ratio, 1) + "x", r.identical ? "yes" : "NO"};
    const nlohmann::json j = {{"bits", r.bits},
                              {"data", r.data},
                              {"threads", r.threads},
                              {"kernel", HammingKernelName(r.kernel)},
                              {"ours_ms", r.ours.median},
                              {"opencv_ms", r.opencv.median},
                              {"ratio", ratio},
                              {"identical", r.identical},
                              {"ours_ns_per_pair", NsPerPair(r.ours.median)},
                              {"opencv_ns_per_pair", NsPerPair(r.opencv.median)},
                              {"scaling", r.scaling},
                              {"ours_cpu_ms", r.ours_cpu.median},
                              {"opencv_cpu_ms", r.opencv_cpu.median},
                              {"cpu_ratio", cpu_ratio}};
    all_identical = all_identical && r.identical;
    kernel_table.AddRow(cells);
    kernel_results.push_back(j);
    if (r.kernel == default_kernel) {
      main_table.AddRow(cells);
      results.push_back(j);
    }
  }
  std::string command = "lowvis bench match --reps " + std::to_string(args.reps);
  if (args.threads > 0) command += " --threads " + std::to_string(args.threads);
  if (!args.data.empty()) command += " --data " + args.data;
  std::cout << "Hamming kNN (k = 2), " << kRows << " queries x " << kRows
            << " train descriptors, kernel " << HammingKernelName(default_kernel) << " (CPU: "
            << CpuFeaturesString() << ")\n\n"
            << main_table.ToString() << "\nEvery kernel:\n\n"
            << kernel_table.ToString() << "\n"
            << "Medians of " << args.reps << " interleaved runs after one warm-up, each timed call "
            << "right after an untimed call of the same method (steady state); speed-up = "
            << "cv::BFMatcher(NORM_HAMMING).knnMatch median / ours, both at the row's thread count "
            << "(cv::setNumThreads); scaling = ours at 1 thread / ours at the row's threads; "
            << "CPU-time speed-up = the same ratio of process CPU times (robust to other load); "
            << "identical = same trainIdx and distance for both neighbours of every query. orb = "
            << "ORB (2000 features per image) on YorkUrban, queries from the first images and train "
            << "from the next; 512-bit orb = each 256-bit descriptor followed by that of the same "
            << "keypoint turned by 90 degrees.\n"
            << "Load average (1 min) at start / end: " << load_start << " / " << load_end << "\n"
            << "Reproduce: " << command << "\n";
  to_stderr.Restore();
  if (!args.json.empty()) {
    WriteJsonOutput(args.json,
                    {{"command", command},
                     {"cpu", CpuFeaturesString()},
                     {"kernel", HammingKernelName(default_kernel)},
                     {"loadavg", {load_start, load_end}},
                     {"results", results},
                     {"kernels", kernel_results}},
                    args.force);
  }
  if (!all_identical) {
    std::cerr << "lowvis: bench match: results differ from cv::BFMatcher (rows marked NO)\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

void AddBenchMatchCommand(CLI::App& bench, Action* action) {
  auto args = std::make_shared<BenchMatchArgs>();
  CLI::App* match = bench.add_subcommand(
      "match", "Time Hamming kNN (k=2) of 2000x2000 ORB and random descriptors against cv::BFMatcher");
  match->add_option("--data", args->data, "Dataset root (default: $LOWVIS_DATA or ../shared/data)");
  match->add_option("--threads", args->threads,
                    "Threads for the all-thread rows (0 = all hardware threads); a 1-thread row is "
                    "always reported")
      ->capture_default_str();
  match->add_option("--reps", args->reps, "Timed repetitions per measurement")->capture_default_str();
  match->add_option("--json", args->json, "Write {command, results: [...], kernels: [...]} to FILE or '-'");
  AddForceFlag(match, &args->force);
  match->callback([args, action] { *action = [args] { return RunBenchMatch(*args); }; });
}

}  // namespace lowvis::cli
