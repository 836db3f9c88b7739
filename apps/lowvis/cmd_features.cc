// lowvis features: keypoints and descriptors of one image.
// lowvis bench features: description and detection times on YorkUrban.
#include <algorithm>
#include <cstdio>
#include <functional>
#include <iostream>
#include <map>
#include <memory>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/yorkurban.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"

namespace lowvis::cli {
namespace {

// Descriptors that only describe keypoints of their own detector.
bool NeedsOwnDetector(const std::string& descriptor) {
  return descriptor == "akaze" || descriptor == "kaze";
}

std::string Hex(const uint8_t* bytes, int n) {
  static const char* const kDigits = "0123456789abcdef";
  std::string s(static_cast<size_t>(2 * n), '0');
  for (int i = 0; i < n; ++i) {
    s[static_cast<size_t>(2 * i)] = kDigits[bytes[i] >> 4];
    s[static_cast<size_t>(2 * i + 1)] = kDigits[bytes[i] & 15];
  }
  return s;
}

struct FeaturesArgs {
  std::string image;
  std::string detector;
  std::string descriptor;
  int max = 2000;
  std::string json;
  std::string draw;
  bool force = false;
};

int RunFeatures(const FeaturesArgs& args) {
  if (args.max < 1) throw UsageError("--max: expected >= 1, got " + std::to_string(args.max));
  const std::string detector_name = !args.detector.empty() ? args.detector
                                    : !args.descriptor.empty() ? DefaultDetectorFor(args.descriptor)
                                                               : "orb";
  if (!args.descriptor.empty() && NeedsOwnDetector(args.descriptor) &&
      detector_name != args.descriptor) {
    throw UsageError("--descriptor " + args.descriptor + " needs --detector " + args.descriptor +
                     " (its keypoints carry the scale-space level), got --detector " +
                     detector_name);
  }
  StdoutToStderr to_stderr(args.json == "-");
  const cv::Mat image = ReadImage(args.image, cv::IMREAD_COLOR);
  const cv::Mat gray = ToGray8(image, args.image);
  const auto detector = CreateKeypointDetector(detector_name, args.max);
  std::vector<cv::KeyPoint> keypoints;
  Timer timer;
  detector->Detect(gray, &keypoints);
  const double detect_ms = timer.ElapsedMs();
  cv::Mat descriptors;
  double describe_ms = 0;
  std::unique_ptr<DescriptorExtractor> extractor;
  if (!args.descriptor.empty()) {
    extractor = CreateDescriptorExtractor(args.descriptor, detector_name);
    timer.Reset();
    extractor->Compute(gray, &keypoints, &descriptors);
    describe_ms = timer.ElapsedMs();
  }
  std::cout << args.image << ": " << keypoints.size() << " keypoints (" << detector_name << ") in "
            << FormatDouble(detect_ms, 2) << " ms";
  if (extractor) {
    std::cout << ", " << descriptors.rows << " descriptors (" << args.descriptor << ", "
              << extractor->DescriptorBytes() << " bytes) in " << FormatDouble(describe_ms, 2)
              << " ms";
  }
  std::cout << "\n";
  if (!args.draw.empty()) {
    cv::Mat canvas;
    cv::drawKeypoints(image, keypoints, canvas, cv::Scalar(0, 255, 0),
                      cv::DrawMatchesFlags::DRAW_RICH_KEYPOINTS);
    WriteImageOutput(args.draw, canvas, args.force);
    std::cout << "  drawn: " << args.draw << "\n";
  }
  to_stderr.Restore();
  if (!args.json.empty()) {
    nlohmann::json out;
    out["image"] = args.image;
    out["detector"] = detector_name;
    out["descriptor"] = args.descriptor.empty() ? nlohmann::json() : nlohmann::json(args.descriptor);
    out["width"] = image.cols;
    out["height"] = image.rows;
    nlohmann::json kps = nlohmann::json::array();
    for (const cv::KeyPoint& kp : keypoints) {
      kps.push_back({kp.pt.x, kp.pt.y, kp.size, kp.angle, kp.response, kp.octave});
    }
    out["keypoints"] = std::move(kps);
    nlohmann::json desc = nlohmann::json::array();
    for (int i = 0; i < descriptors.rows; ++i) {
      if (descriptors.type() == CV_8U) {
        desc.push_back(Hex(descriptors.ptr<uint8_t>(i), descriptors.cols));
      } else {
        const float* row = descriptors.ptr<float>(i);
        desc.push_back(std::vector<float>(row, row + descriptors.cols));
      }
    }
    out["descriptors"] = std::move(desc);
    out["ms"] = {{"detect", detect_ms}, {"describe", describe_ms}};
    WriteJsonOutput(args.json, out, args.force);
  }
  return kExitOk;
}

// ---------------------------------------------------------------------------

struct BenchArgs {
  std::string data;
  int threads = 0;
  int reps = 3;
  int images = 10;
  std::string json;
  bool force = false;
};

constexpr int kBenchFeatures = 2000;

struct BenchRow {
  std::string kind;  // "describe" or "detect"
  std::string name;  // descriptor or detector
  std::string keypoints_from;
  std::string size;
  int threads = 1;
  double keypoints = 0;  // mean per image
  double median_ms = 0;
  double ratio = 0;
};

// Median over images of the per-image median of `reps` timed calls (after
// one warm-up), images spread over `threads` threads. `work(i)` runs once on
// image i and returns the number of keypoints it produced.
std::pair<double, double> TimeOverImages(int images, int reps, int threads,
                                         const std::function<int(int)>& work) {
  std::vector<double> per_image(static_cast<size_t>(images));
  std::vector<int> counts(static_cast<size_t>(images));
  ParallelFor(0, images, threads, [&](int i) {
    // Detectors and descriptors that take over half a second run once.
    Timer warm;
    counts[static_cast<size_t>(i)] = work(i);
    const int n_reps = warm.ElapsedMs() > 500 ? 1 : reps;
    std::vector<double> t;
    for (int r = 0; r < n_reps; ++r) {
      Timer timer;
      work(i);
      t.push_back(timer.ElapsedMs());
    }
    per_image[static_cast<size_t>(i)] = Summarize(t).median;
  });
  double mean_count = 0;
  for (const int c : counts) mean_count += c;
  return {Summarize(per_image).median, images ? mean_count / images : 0.0};
}

int RunBenchFeatures(const BenchArgs& args) {
  if (args.reps < 1) throw UsageError("--reps: expected >= 1, got " + std::to_string(args.reps));
  if (args.threads < 0) throw UsageError("--threads: expected >= 0, got " + std::to_string(args.threads));
  if (args.images < 0) throw UsageError("--images: expected >= 0, got " + std::to_string(args.images));
  cv::setNumThreads(1);  // parallelism is over images (docs/conventions.md)
  StdoutToStderr to_stderr(args.json == "-");
  const std::string york = RequireDataset("yorkurban", args.data);
  const YorkUrbanDataset dataset = LoadYorkUrban(york);
  std::vector<cv::Mat> base, upscaled;
  for (const auto& im : dataset.images) {
    if (args.images > 0 && static_cast<int>(base.size()) >= args.images) break;
    base.push_back(ToGray8(ReadImage(im.image_path, cv::IMREAD_GRAYSCALE), im.image_path));
    cv::Mat up;
    cv::resize(base.back(), up, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
    upscaled.push_back(up);
  }
  if (base.empty()) throw IoError(york, "no images");
  const int all = ResolveThreads(args.threads);
  std::vector<int> thread_counts = {1};
  if (all > 1) thread_counts.push_back(all);
  const int n = static_cast<int>(base.size());

  std::vector<BenchRow> rows;
  const std::vector<std::pair<std::string, const std::vector<cv::Mat>*>> sets = {
      {std::to_string(base[0].cols) + "x" + std::to_string(base[0].rows), &base},
      {std::to_string(upscaled[0].cols) + "x" + std::to_string(upscaled[0].rows), &upscaled}};
  for (const auto& [size, images] : sets) {
    // The same keypoints for every descriptor: our "orb" detector's 2000, or
    // for AKAZE/KAZE their own detector's (their descriptors need them).
    std::map<std::string, std::vector<std::vector<cv::KeyPoint>>> keypoints;
    auto keypoints_for = [&](const std::string& detector) -> const std::vector<std::vector<cv::KeyPoint>>& {
      auto it = keypoints.find(detector);
      if (it != keypoints.end()) return it->second;
      std::vector<std::vector<cv::KeyPoint>> k(images->size());
      const auto det = CreateKeypointDetector(detector, kBenchFeatures);
      ParallelFor(0, n, all, [&](int i) { det->Detect((*images)[static_cast<size_t>(i)], &k[static_cast<size_t>(i)]); });
      return keypoints.emplace(detector, std::move(k)).first->second;
    };
    for (const int threads : thread_counts) {
      const size_t first = rows.size();
      for (const std::string& name : DescriptorExtractorNames()) {
        const std::string from = NeedsOwnDetector(name) ? name : "orb";
        std::cerr << "bench features: describe " << name << " " << size << " threads=" << threads << "\n";
        const auto& kps = keypoints_for(from);
        const auto extractor = CreateDescriptorExtractor(name, from);
        const auto [ms, count] = TimeOverImages(n, args.reps, threads, [&](int i) {
          std::vector<cv::KeyPoint> k = kps[static_cast<size_t>(i)];
          cv::Mat d;
          extractor->Compute((*images)[static_cast<size_t>(i)], &k, &d);
          return d.rows;
        });
        rows.push_back({"describe", name, from, size, threads, count, ms, 0});
      }
      double orb_ms = 0;
      for (size_t i = first; i < rows.size(); ++i) {
        if (rows[i].name == "orb") orb_ms = rows[i].median_ms;
      }
      for (size_t i = first; i < rows.size(); ++i) rows[i].ratio = orb_ms > 0 ? rows[i].median_ms / orb_ms : 0;
      const size_t first_detect = rows.size();
      for (const std::string& name : KeypointDetectorNames()) {
        std::cerr << "bench features: detect " << name << " " << size << " threads=" << threads << "\n";
        const auto det = CreateKeypointDetector(name, kBenchFeatures);
        const auto [ms, count] = TimeOverImages(n, args.reps, threads, [&](int i) {
          std::vector<cv::KeyPoint> k;
          det->Detect((*images)[static_cast<size_t>(i)], &k);
          return static_cast<int>(k.size());
        });
        rows.push_back({"detect", name, name, size, threads, count, ms, 0});
      }
      double cv_orb_ms = 0;
      for (size_t i = first_detect; i < rows.size(); ++i) {
        if (rows[i].name == "opencv-orb") cv_orb_ms = rows[i].median_ms;
      }
      for (size_t i = first_detect; i < rows.size(); ++i) {
        rows[i].ratio = cv_orb_ms > 0 ? rows[i].median_ms / cv_orb_ms : 0;
      }
    }
  }

  MarkdownTable describe({"descriptor", "keypoints from", "size", "threads", "keypoints",
                          "median ms", "ratio to ORB"});
  MarkdownTable detect({"detector", "size", "threads", "keypoints", "median ms",
                        "ratio to OpenCV ORB"});
  nlohmann::json results = nlohmann::json::array();
  for (const BenchRow& r : rows) {
    if (r.kind == "describe") {
      describe.AddRow({r.name, r.keypoints_from, r.size, std::to_string(r.threads),
                       FormatDouble(r.keypoints, 0), FormatDouble(r.median_ms, 3),
                       FormatDouble(r.ratio, 2) + "x"});
      results.push_back({{"kind", "describe"}, {"descriptor", r.name}, {"detector", r.keypoints_from},
                         {"size", r.size}, {"threads", r.threads}, {"keypoints", r.keypoints},
                         {"median_ms", r.median_ms}, {"ratio_to_orb", r.ratio}, {"images", n}});
    } else {
      detect.AddRow({r.name, r.size, std::to_string(r.threads), FormatDouble(r.keypoints, 0),
                     FormatDouble(r.median_ms, 3), FormatDouble(r.ratio, 2) + "x"});
      results.push_back({{"kind", "detect"}, {"descriptor", nullptr}, {"detector", r.name},
                         {"size", r.size}, {"threads", r.threads}, {"keypoints", r.keypoints},
                         {"median_ms", r.median_ms}, {"ratio_to_orb", r.ratio}, {"images", n}});
    }
  }
  std::string command = "lowvis bench features --reps " + std::to_string(args.reps) +
                        " --images " + std::to_string(args.images);
  if (args.threads > 0) command += " --threads " + std::to_string(args.threads);
  if (!args.data.empty()) command += " --data " + args.data;
  std::cout << "Description of the same " << kBenchFeatures
            << " keypoints per image (our \"orb\" detector; AKAZE and KAZE on their own detector's), "
               "ratio = median / OpenCV ORB descriptor median at the same size and threads:\n\n"
            << describe.ToString() << "\n"
            << "Detection of up to " << kBenchFeatures
            << " keypoints, ratio = median / OpenCV ORB detector (cv::ORB::create(2000)->detect) median:\n\n"
            << detect.ToString() << "\n"
            << "Median over " << n << " YorkUrban images of the per-image median of " << args.reps
            << " runs (after one warm-up; one run when the warm-up took over 500 ms); OpenCV "
               "single-threaded, threads = images in parallel.\n"
            << "Reproduce: " << command << "\n";
  to_stderr.Restore();
  if (!args.json.empty()) {
    WriteJsonOutput(args.json, {{"command", command}, {"results", results}}, args.force);
  }
  return kExitOk;
}

}  // namespace

void AddFeaturesCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<FeaturesArgs>();
  CLI::App* cmd = app.add_subcommand("features", "Detect keypoints and compute descriptors of an image");
  cmd->add_option("IMAGE", args->image, "Input image (any format OpenCV reads)")->required();
  cmd->add_option("--detector", args->detector,
                  "Keypoint detector (default: the descriptor's own, else orb)")
      ->check(CLI::IsMember(KeypointDetectorNames()));
  cmd->add_option("--descriptor", args->descriptor, "Descriptor (default: none, keypoints only)")
      ->check(CLI::IsMember(DescriptorExtractorNames()));
  cmd->add_option("--max", args->max, "Maximum number of keypoints")->capture_default_str();
  cmd->add_option("--json", args->json,
                  "Write {image, detector, descriptor, width, height, keypoints: [[x, y, size, angle, "
                  "response, octave]], descriptors: [hex string per binary row (byte 0 first) | "
                  "numbers per float row], ms: {detect, describe}} to FILE or '-'; row i describes "
                  "keypoint i (descriptors may drop keypoints they cannot describe)");
  cmd->add_option("--draw", args->draw, "Write the image with its keypoints drawn to FILE");
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunFeatures(*args); }; });
}

void AddBenchFeaturesCommand(CLI::App& bench, Action* action) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "features",
      "Time every descriptor on the same 2000 keypoints and every detector, on YorkUrban at 640x480 "
      "and 2x upscaled");
  cmd->add_option("--data", args->data, "Dataset root (default: $LOWVIS_DATA or ../shared/data)");
  cmd->add_option("--threads", args->threads,
                  "Threads for the all-thread rows (0 = all hardware threads); a 1-thread row is "
                  "always reported")
      ->capture_default_str();
  cmd->add_option("--reps", args->reps, "Timed repetitions per image")->capture_default_str();
  cmd->add_option("--images", args->images,
                  "Use the first N images by name (0 = all 51; KAZE and SIFT take seconds per image at "
                  "1280x960)")
      ->capture_default_str();
  cmd->add_option("--json", args->json,
                  "Write {command, results: [{kind, descriptor, detector, size, threads, keypoints, "
                  "median_ms, ratio_to_orb, images}]} to FILE or '-'");
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunBenchFeatures(*args); }; });
}

}  // namespace lowvis::cli
