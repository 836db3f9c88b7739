// lowvis make-sequences: HPatches-layout sequences from real images.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/eval/sequences.h"
#include "lowvis/train/patch_mining.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct MakeSequencesArgs {
  std::vector<std::string> images;  // directories or files
  std::string out;
  uint64_t seed = 1;
  int count = 0;  // 0 = one per input image
  bool force = false;
};

int RunMakeSequences(const MakeSequencesArgs& args) {
  if (args.count < 0) throw UsageError("--count: expected >= 0, got " + std::to_string(args.count));
  const std::vector<std::string> files = ListImages(args.images);  // recursive, sorted
  if (files.empty()) throw UsageError("--images: no image files found");
  const int count = args.count > 0 ? args.count : static_cast<int>(files.size());
  EnsureDirectory(args.out);
  // Refuse before writing anything if any target sequence already exists.
  std::vector<std::string> dirs;
  for (int i = 0; i < count; ++i) {
    const std::string& src = files[static_cast<size_t>(i) % files.size()];
    const std::string name = "s" + std::to_string(i + 1) + "_" + Stem(src);
    dirs.push_back((fs::path(args.out) / name).string());
    if (!args.force && fs::exists(dirs.back())) {
      throw IoError(dirs.back(), "exists (pass --force to replace it)");
    }
  }
  for (int i = 0; i < count; ++i) {
    const std::string& src = files[static_cast<size_t>(i) % files.size()];
    const cv::Mat image = ReadImage(src, cv::IMREAD_COLOR);
    const Sequence seq = MakeSequence(image, args.seed * 1000003ULL + static_cast<uint64_t>(i));
    WriteSequence(dirs[i], seq, args.force);
    std::cout << dirs[i] << " <- " << src << "\n";
  }
  std::cout << count << " sequences written to " << args.out << " (seed " << args.seed << ")\n";
  return kExitOk;
}

}  // namespace

void AddMakeSequencesCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<MakeSequencesArgs>();
  CLI::App* cmd = app.add_subcommand(
      "make-sequences",
      "Write HPatches-layout sequences (1.ppm..6.ppm, H_1_2..H_1_6) from real images under random "
      "homographies and photometric changes");
  cmd->add_option("--images", args->images, "Image files or directories (searched recursively)")
      ->required();
  cmd->add_option("--out", args->out, "Output directory (one sub-directory per sequence)")->required();
  cmd->add_option("--seed", args->seed, "Seed; the same seed gives the same sequences")->capture_default_str();
  cmd->add_option("--count", args->count, "Number of sequences (0 = one per image; cycles the images)")
      ->capture_default_str();
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunMakeSequences(*args); }; });
}

}  // namespace lowvis::cli
