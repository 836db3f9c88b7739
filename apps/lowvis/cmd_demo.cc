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
#include "lowvis/eval/homography_io.h"
#include "lowvis/eval/line_runs.h"
#include "lowvis/eval/matching_runs.h"
#include "lowvis/eval/report.h"

namespace lowvis::cli {

namespace {
namespace fs = std::filesystem;

// The descriptors the demo compares: every registered one with its own detector.
std::vector<std::string> DemoDescriptors() { return DescriptorExtractorNames(); }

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
    const std::vector<LineTiming> both = TimeLineDetectors(
        {[] { return CreateLineDetector("elsed"); }, [] { return CreateLineDetector("lsd"); }}, {gray},
        args.reps, 1);
    const LineTiming& te = both[0];
    const LineTiming& tl = both[1];
    const Segments segments = elsed->Detect(gray);
    const std::string drawn = (fs::path(args.out) / (Stem(f) + "_elsed.png")).string();
    WriteImageOutput(drawn, DrawSegmentsOverlay(colour, segments), args.force);
    table.AddRow({f, std::to_string(gray.cols) + "x" + std::to_string(gray.rows),
                  std::to_string(segments.size()), FormatDouble(te.median_ms, 2),
                  FormatDouble(tl.mean_segments, 0), FormatDouble(tl.median_ms, 2),
                  FormatDouble(tl.median_ms / te.median_ms, 1) + "x"});
  }
  // Vanishing points and the horizon of the building pictures.
  const std::vector<std::string> buildings = {"building.jpg", "leuvenA.jpg", "leuvenB.jpg"};
  MarkdownTable vp_table({"image", "segments", "FSG lines", "VPs", "zenith", "horizon slope (deg)",
                          "FSG ms", "VP ms"});
  for (const std::string& f : buildings) {
    const std::string path = (fs::path(args.samples) / f).string();
    const cv::Mat colour = ReadImage(path, cv::IMREAD_COLOR);
    std::vector<std::string> row;
    const cv::Mat drawn = DemoVanishingPoints(colour, &row);
    WriteImageOutput((fs::path(args.out) / (Stem(f) + "_vp.png")).string(), drawn, args.force);
    row.insert(row.begin(), f);
    vp_table.AddRow(row);
  }
  // Local features: graf1 -> graf3 with the ground truth H1to3p.xml.
  const std::string g1 = (fs::path(args.samples) / "graf1.png").string();
  const std::string g3 = (fs::path(args.samples) / "graf3.png").string();
  const cv::Mat graf1 = ReadImage(g1, cv::IMREAD_COLOR), graf3 = ReadImage(g3, cv::IMREAD_COLOR);
  const cv::Matx33d truth = ReadHomography((fs::path(args.samples) / "H1to3p.xml").string());
  MarkdownTable match_table({"descriptor", "detector", "bytes", "keypoints", "matches", "correct (< 3 px)",
                             "correct %", "inliers", "corner error px", "describe ms"});
  MatchOptions match;
  match.ratio = 0.8f;
  for (const std::string& name : DemoDescriptors()) {
    const std::string det = DefaultDetectorFor(name);
    const auto detector = CreateKeypointDetector(det, 2000);
    const auto extractor = CreateDescriptorExtractor(name, det);
    const PairFeatures f = MatchImagePair(*detector, *extractor, graf1, graf3, match, HomographyOptions{});
    const std::vector<double> errors = MatchReprojectionErrors(f.keypoints1, f.keypoints2, f.matches, truth);
    std::vector<uint8_t> good;
    int correct = 0;
    for (double e : errors) {
      good.push_back(e < 3.0 ? 1 : 0);
      correct += good.back();
    }
    const double corner = f.estimate.ok ? CornerError(f.estimate.H, truth, graf1.size()) : -1;
    WriteImageOutput((fs::path(args.out) / ("graf_matches_" + name + ".png")).string(),
                     DrawMatchesOverlay(graf1, f.keypoints1, graf3, f.keypoints2, f.matches, good), args.force);
    match_table.AddRow({name, det, std::to_string(extractor->DescriptorBytes()),
                        std::to_string((f.keypoints1.size() + f.keypoints2.size()) / 2), std::to_string(f.matches.size()),
                        std::to_string(correct),
                        FormatDouble(f.matches.empty() ? 0.0 : 100.0 * correct / f.matches.size(), 1),
                        std::to_string(f.estimate.num_inliers), corner >= 0 ? FormatDouble(corner, 2) : "failed",
                        FormatDouble(f.describe_ms / 2, 1)});
  }
  std::cout << "ELSED line segments on the opencv-doc sample images (" << args.samples << ")\n\n"
            << table.ToString() << "\nMedian of " << args.reps << " runs, one thread.\n\n"
            << "Full lines (FSG), vanishing points and horizon (uncalibrated, self-calibrated "
               "focal), segments coloured by VP, horizon in yellow (*_vp.png)\n\n"
            << vp_table.ToString()
            << "\nLocal features, graf1.png -> graf3.png (ground truth H1to3p.xml), up to 2000 keypoints, ratio "
               "test 0.8, USAC homography; matches drawn in graf_matches_<descriptor>.png (green: correct)\n\n"
            << match_table.ToString() << "\n"
            << DemoSlam(args.samples, args.out, args.force) << "\nDrawings: " << fs::absolute(args.out).string()
            << "/\n";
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
