// lowvis demo: the main job on the embedded sample images (Debian opencv-doc).
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/baselines/line_baselines.h"
#include "lowvis/core/image.h"
#include "lowvis/eval/line_runs.h"
#include "lowvis/eval/report.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct DemoArgs {
  std::string samples = "/usr/share/doc/opencv-doc/examples/data";
  std::string out = "lowvis-demo";
  int reps = 5;
  bool force = false;
};

int RunDemo(const DemoArgs& args) {
  if (args.reps < 1) throw UsageError("--reps: expected >= 1, got " + std::to_string(args.reps));
  cv::setNumThreads(1);
  const std::vector<std::string> files = {"building.jpg", "graf1.png",    "graf3.png", "leuvenA.jpg",
                                          "leuvenB.jpg",  "aero1.jpg",    "aero3.jpg", "box.png",
                                          "box_in_scene.png"};
  EnsureDirectory(args.out);
  MarkdownTable table({"image", "size", "ELSED segments", "ELSED ms", "LSD segments", "LSD ms",
                       "speed-up"});
  auto elsed = CreateLineDetector("elsed");
  for (const std::string& f : files) {
    const std::string path = (fs::path(args.samples) / f).string();
    const cv::Mat colour = ReadImage(path, cv::IMREAD_COLOR);
    const cv::Mat gray = ToGray8(colour, path);
    const LineTiming te =
        TimeLineDetector([] { return CreateLineDetector("elsed"); }, {gray}, args.reps, 1);
    const LineTiming tl =
        TimeLineDetector([] { return CreateLineDetector("lsd"); }, {gray}, args.reps, 1);
    const Segments segments = elsed->Detect(gray);
    const std::string drawn = (fs::path(args.out) / (Stem(f) + "_elsed.png")).string();
    WriteImageOutput(drawn, DrawSegmentsOverlay(colour, segments), args.force);
    table.AddRow({f, std::to_string(gray.cols) + "x" + std::to_string(gray.rows),
                  std::to_string(segments.size()), FormatDouble(te.median_ms, 2),
                  FormatDouble(tl.mean_segments, 0), FormatDouble(tl.median_ms, 2),
                  FormatDouble(tl.median_ms / te.median_ms, 1) + "x"});
  }
  std::cout << "ELSED line segments on the opencv-doc sample images (" << args.samples << ")\n\n"
            << table.ToString() << "\nMedian of " << args.reps
            << " runs, one thread. Drawings: " << fs::absolute(args.out).string() << "/\n";
  return kExitOk;
}

}  // namespace

void AddDemoCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* demo = app.add_subcommand("demo", "Run the main job on the embedded sample images");
  demo->add_option("--samples", args->samples, "Folder of the opencv-doc sample images")
      ->capture_default_str();
  demo->add_option("--out", args->out, "Output folder for the drawings")->capture_default_str();
  demo->add_option("--reps", args->reps, "Timed repetitions per image")->capture_default_str();
  AddForceFlag(demo, &args->force);
  demo->callback([args, action] { *action = [args] { return RunDemo(*args); }; });
}

}  // namespace lowvis::cli
