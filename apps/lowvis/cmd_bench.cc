// lowvis bench lines: every line detector, one process, one run, same images.
#include <iostream>
#include <memory>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/baselines/line_baselines.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/line_runs.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/yorkurban.h"

namespace lowvis::cli {
namespace {

struct BenchArgs {
  std::string data;
  int threads = 0;
  int reps = 5;
  std::string json;
  bool force = false;
};

int RunBenchLines(const BenchArgs& args) {
  if (args.reps < 1) throw UsageError("--reps: expected >= 1, got " + std::to_string(args.reps));
  if (args.threads < 0) throw UsageError("--threads: expected >= 0, got " + std::to_string(args.threads));
  // Our code and OpenCV's run single-threaded inside a call; parallelism is
  // over images, so OpenCV's own pool is switched off for a fair comparison.
  cv::setNumThreads(1);
  // With "--json -" the report and library diagnostics go to stderr.
  StdoutToStderr to_stderr(args.json == "-");
  const std::string york = RequireDataset("yorkurban", args.data);
  const YorkUrbanDataset dataset = LoadYorkUrban(york);
  std::vector<cv::Mat> base, upscaled;
  for (const auto& im : dataset.images) {
    base.push_back(ToGray8(ReadImage(im.image_path, cv::IMREAD_GRAYSCALE), im.image_path));
    cv::Mat up;
    cv::resize(base.back(), up, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
    upscaled.push_back(up);
  }
  const int all = ResolveThreads(args.threads);
  std::vector<int> thread_counts = {1};
  if (all > 1) thread_counts.push_back(all);

  struct Row {
    std::string detector, size;
    LineTiming t;
    double ratio = 0;
  };
  std::vector<Row> rows;
  const std::vector<std::pair<std::string, const std::vector<cv::Mat>*>> sets = {
      {std::to_string(base[0].cols) + "x" + std::to_string(base[0].rows), &base},
      {std::to_string(upscaled[0].cols) + "x" + std::to_string(upscaled[0].rows), &upscaled}};
  for (const auto& [size, images] : sets) {
    for (const int threads : thread_counts) {
      const size_t first = rows.size();
      double lsd_ms = 0;
      std::cerr << "bench lines: every detector, " << size << " threads=" << threads << "\n";
      const std::vector<std::string> names = LineDetectorNames();
      std::vector<LineDetectorFactory> factories;
      factories.reserve(names.size());
      for (const std::string& name : names) factories.emplace_back([name] { return CreateLineDetector(name); });
      const std::vector<LineTiming> timings = TimeLineDetectors(factories, *images, args.reps, threads);
      for (size_t d = 0; d < names.size(); ++d) {
        if (names[d] == "lsd") lsd_ms = timings[d].median_ms;
        rows.push_back({names[d], size, timings[d], 0});
      }
      for (size_t i = first; i < rows.size(); ++i) {
        rows[i].ratio = rows[i].t.median_ms > 0 ? lsd_ms / rows[i].t.median_ms : 0;
      }
    }
  }

  MarkdownTable table({"detector", "size", "threads", "images", "median ms", "min-max ms",
                       "segments/image", "speed-up vs LSD"});
  nlohmann::json results = nlohmann::json::array();
  for (const Row& r : rows) {
    table.AddRow({r.detector, r.size, std::to_string(r.t.threads), std::to_string(r.t.images),
                  FormatDouble(r.t.median_ms, 3),
                  FormatDouble(r.t.min_ms, 2) + "-" + FormatDouble(r.t.max_ms, 2),
                  FormatDouble(r.t.mean_segments, 1), FormatDouble(r.ratio, 2) + "x"});
    results.push_back({{"detector", r.detector},
                       {"size", r.size},
                       {"threads", r.t.threads},
                       {"images", r.t.images},
                       {"median_ms", r.t.median_ms},
                       {"min_ms", r.t.min_ms},
                       {"max_ms", r.t.max_ms},
                       {"segments", r.t.mean_segments},
                       {"ratio_to_lsd", r.ratio}});
  }
  std::string command = "lowvis bench lines --reps " + std::to_string(args.reps);
  if (args.threads > 0) command += " --threads " + std::to_string(args.threads);
  if (!args.data.empty()) command += " --data " + args.data;
  std::cout << table.ToString() << "\n"
            << "Median over " << base.size() << " YorkUrban images of the per-image median of "
            << args.reps << " runs; the detectors are interleaved (per image and round, each "
            << "detector once untimed, then once timed); speed-up = LSD median / detector median "
            << "at the same size and thread count.\n"
            << "Reproduce: " << command << "\n";
  to_stderr.Restore();
  if (!args.json.empty()) {
    WriteJsonOutput(args.json, {{"command", command}, {"results", results}}, args.force);
  }
  return kExitOk;
}

}  // namespace

void AddBenchLinesCommand(CLI::App& bench, Action* action) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* lines = bench.add_subcommand(
      "lines", "Time every line detector on YorkUrban at 640x480 and 2x upscaled");
  lines->add_option("--data", args->data, "Dataset root (default: $LOWVIS_DATA or ../shared/data)");
  lines->add_option("--threads", args->threads,
                    "Threads for the all-thread rows (0 = all hardware threads); a 1-thread row is "
                    "always reported")
      ->capture_default_str();
  lines->add_option("--reps", args->reps, "Timed repetitions per image")->capture_default_str();
  lines->add_option("--json", args->json, "Write {command, results: [...]} to FILE or '-'");
  AddForceFlag(lines, &args->force);
  lines->callback([args, action] { *action = [args] { return RunBenchLines(*args); }; });
}

}  // namespace lowvis::cli
