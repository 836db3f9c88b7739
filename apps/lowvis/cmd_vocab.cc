// lowvis vocab train: a vocabulary tree of binary words from images.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/timer.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/place/vocabulary.h"
#include "lowvis/train/patch_mining.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct VocabTrainArgs {
  std::vector<std::string> images;
  std::string descriptor = "orb";
  int k = 10;
  int levels = 4;
  int max_features = 1000;
  int iterations = 10;
  uint64_t seed = 1;
  std::string out;
  bool force = false;
};

// "[#####     ] 50 % ETA 12 s" on stderr, redrawn in place.
// Redrawn only when the percentage changes, so that logs stay short.
void DrawProgress(const char* what, size_t done, size_t total, const Timer& timer) {
  const double f = total > 0 ? std::min(1.0, static_cast<double>(done) / total) : 1.0;
  static int last_percent = -1;
  static const char* last_what = nullptr;
  const int percent = static_cast<int>(f * 100);
  if (percent == last_percent && what == last_what && done < total) return;
  last_percent = percent;
  last_what = what;
  const int filled = static_cast<int>(f * 30);
  const double elapsed = timer.ElapsedMs() / 1000.0;
  const double eta = f > 0 ? elapsed * (1 - f) / f : 0;
  std::fprintf(stderr, "\r%s [%-30s] %3d %% ETA %5.0f s", what, std::string(filled, '#').c_str(),
               static_cast<int>(f * 100), eta);
  if (done >= total) std::fprintf(stderr, "\n");
}

int RunVocabTrain(const VocabTrainArgs& args) {
  if (!args.force && fs::exists(args.out)) throw IoError(args.out, "exists (pass --force to replace it)");
  const std::vector<std::string> files = ListImages(args.images);  // recursive, sorted
  if (files.empty()) throw UsageError("--images: no image files found");
  const auto extractor = CreateDescriptorExtractor(args.descriptor);
  if (extractor->Norm() != cv::NORM_HAMMING) {
    throw UsageError("--descriptor: expected a binary (Hamming) descriptor, got " + args.descriptor);
  }
  const auto detector = CreateKeypointDetector(DefaultDetectorFor(args.descriptor), args.max_features);
  std::vector<cv::Mat> per_image;
  Timer timer;
  size_t total = 0;
  for (size_t i = 0; i < files.size(); ++i) {
    const cv::Mat img = ReadImage(files[i], cv::IMREAD_GRAYSCALE);
    std::vector<cv::KeyPoint> kps;
    detector->Detect(img, &kps);
    cv::Mat d;
    extractor->Compute(img, &kps, &d);
    total += static_cast<size_t>(d.rows);
    per_image.push_back(d);
    DrawProgress("features", i + 1, files.size(), timer);
  }
  VocabularyOptions o;
  o.k = args.k;
  o.levels = args.levels;
  o.max_iterations = args.iterations;
  o.seed = args.seed;
  Timer train_timer;
  const Vocabulary voc = Vocabulary::Train(
      per_image, o, [&](size_t done, size_t expected) { DrawProgress("k-means ", done, expected, train_timer); });
  voc.Save(args.out);
  std::cout << args.out << ": " << voc.NumWords() << " words (k " << args.k << ", " << args.levels << " levels) from "
            << total << " " << args.descriptor << " descriptors of " << files.size() << " images in "
            << timer.ElapsedMs() / 1000.0 << " s\nReproduce: lowvis vocab train --images";
  for (const std::string& in : args.images) std::cout << " " << in;
  std::cout << " --descriptor " << args.descriptor << " --k " << args.k << " --levels " << args.levels
            << " --max-features " << args.max_features << " --seed " << args.seed << " --out " << args.out << "\n";
  return kExitOk;
}

}  // namespace

void AddVocabCommand(CLI::App& app, Action* action) {
  CLI::App* vocab = app.add_subcommand("vocab", "Vocabulary trees of binary words");
  vocab->require_subcommand(1);
  auto args = std::make_shared<VocabTrainArgs>();
  CLI::App* train = vocab->add_subcommand("train", "Train a vocabulary tree (hierarchical k-means++, TF-IDF)");
  train->add_option("--images", args->images, "Image files or directories (searched recursively)")->required();
  train->add_option("--descriptor", args->descriptor, "Binary descriptor")->capture_default_str();
  train->add_option("--k", args->k, "Branching factor")->check(CLI::Range(2, 255))->capture_default_str();
  train->add_option("--levels", args->levels, "Depth")->check(CLI::Range(1, 8))->capture_default_str();
  train->add_option("--max-features", args->max_features, "Keypoints per image")->capture_default_str();
  train->add_option("--iterations", args->iterations, "k-means iterations per node")->capture_default_str();
  train->add_option("--seed", args->seed, "Seed")->capture_default_str();
  train->add_option("--out", args->out, "Output vocabulary file")->required();
  AddForceFlag(train, &args->force);
  train->callback([args, action] { *action = [args] { return RunVocabTrain(*args); }; });
}

}  // namespace lowvis::cli
