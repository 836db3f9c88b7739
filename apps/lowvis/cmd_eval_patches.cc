// lowvis eval patches: HPatches-style patch verification and matching
// (METHODS §4.1) on 32x32 patch sets mined from held-out images under random
// homographies and photometric changes (lowvis_train's miner).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include <opencv2/core.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/report.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/learned/learned_descriptor.h"
#include "lowvis/train/patch_eval.h"
#include "lowvis/train/patch_mining.h"
#include "lowvis/train/trainers.h"

namespace lowvis::cli {
namespace {

struct EvalPatchesArgs {
  std::vector<std::string> images;
  std::string data;
  int holdout_every = 5;
  std::string descriptors =
      "orb,brief,sift,beblid-256,beblid-512,bad-256,bad-512,hashsift-256,hashsift-512";
  uint64_t seed = 2024;
  int views = 3;
  int threads = 0;
  std::string json;
  bool force = false;
};

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string t;
  while (std::getline(in, t, ',')) {
    if (!t.empty()) out.push_back(t);
  }
  return out;
}

// Descriptors of every patch with an extractor that is not one of ours: each
// patch is centred in a 128x128 canvas with a replicated border and described
// at its centre with angle 0 (patches are already rectified) and the size
// that makes the extractor's window 32 px (DefaultPatchScale of its detector).
cv::Mat DescribeWithExtractor(const DescriptorExtractor& ex, const std::string& name, const PatchSet& set,
                              int threads, int* missing) {
  const std::string detector = DefaultDetectorForAny(name);
  const float size = static_cast<float>(32.0 / DefaultPatchScale(detector));
  const int n = set.size();
  const int cols = ex.DescriptorType() == CV_32F ? ex.DescriptorBytes() / 4 : ex.DescriptorBytes();
  cv::Mat out(n, cols, ex.DescriptorType(), cv::Scalar(0));
  std::vector<uint8_t> miss(static_cast<size_t>(n), 0);
  ParallelFor(0, n, threads, [&](int i) {
    cv::Mat canvas;
    cv::copyMakeBorder(set.Patch(i), canvas, 48, 48, 48, 48, cv::BORDER_REPLICATE);
    std::vector<cv::KeyPoint> kps = {cv::KeyPoint(63.5f, 63.5f, size, 0.0f)};
    cv::Mat d;
    ex.Compute(canvas, &kps, &d);
    if (d.rows == 1) d.copyTo(out.row(i));
    else miss[static_cast<size_t>(i)] = 1;
  });
  *missing = static_cast<int>(std::count(miss.begin(), miss.end(), 1));
  return out;
}

int RunEvalPatches(const EvalPatchesArgs& a) {
  std::vector<std::string> inputs = a.images;
  if (inputs.empty()) inputs.push_back(RequireDataset("yorkurban", a.data));
  const std::vector<std::string> all = ListImages(inputs);
  std::vector<std::string> held;
  for (size_t i = 0; i < all.size(); ++i) {
    if (a.holdout_every <= 0 || i % static_cast<size_t>(a.holdout_every) == 0) held.push_back(all[i]);
  }
  if (held.empty()) throw IoError(inputs.front(), "no images found");
  const std::vector<std::string> names = Split(a.descriptors);
  if (names.empty()) throw UsageError("--descriptors: expected a comma-separated list");
  StdoutToStderr to_stderr(a.json == "-");
  MiningOptions m;
  m.views = a.views;
  m.threads = a.threads;
  Timer timer;
  const PatchSet set = MinePatches(held, a.seed, m);
  const PatchPairs pairs = ValidationPairs(set, a.seed + 7);
  std::cout << "Mined " << set.size() << " patches from " << held.size() << " held-out images ("
            << a.views << " views each) in " << FormatDouble(timer.ElapsedMs() / 1000.0, 1) << " s; "
            << pairs.size() << " verification pairs (1:5 positives, half the negatives from the same image)\n";
  MarkdownTable table({"descriptor", "bytes", "FPR95", "verification AP", "matching mAP", "ms / 1k patches"});
  nlohmann::json results = nlohmann::json::array();
  for (const std::string& name : names) {
    std::unique_ptr<DescriptorExtractor> ex;
    const bool is_file = name.size() > 4 && name.substr(name.size() - 4) == ".txt";
    bool ours = is_file;
    if (is_file) {
      ex = LoadLearnedDescriptor(name);
    } else {
      for (const std::string& n : LearnedDescriptorNames()) ours = ours || n == name;
      ex = CreateAnyDescriptorExtractor(name);
    }
    Timer t;
    cv::Mat d;
    int missing = 0;
    if (ours) ComputeLearnedFromPatches(*ex, set.patches, &d);
    else d = DescribeWithExtractor(*ex, name, set, a.threads, &missing);
    const double ms = t.ElapsedMs() * 1000.0 / std::max(1, set.size());
    const PatchScores s = EvaluatePatchDescriptors(d, set, pairs, a.threads);
    table.AddRow({name, std::to_string(ex->DescriptorBytes()), FormatDouble(s.fpr95, 3),
                  FormatDouble(s.verification_ap, 3), FormatDouble(s.matching_map, 3), FormatDouble(ms, 1)});
    results.push_back({{"descriptor", name}, {"bytes", ex->DescriptorBytes()}, {"fpr95", s.fpr95},
                       {"verification_ap", s.verification_ap}, {"matching_map", s.matching_map},
                       {"undescribed_patches", missing}, {"ms_per_1k_patches", ms}});
    if (missing > 0) std::cout << "  " << name << ": " << missing << " patches not described (zero rows)\n";
  }
  std::string command = "lowvis eval patches --descriptors " + a.descriptors + " --seed " + std::to_string(a.seed) +
                        " --views " + std::to_string(a.views) + " --holdout-every " + std::to_string(a.holdout_every);
  for (const std::string& i : a.images) command += " --images " + i;
  if (!a.data.empty()) command += " --data " + a.data;
  std::cout << table.ToString() << "\n"
            << "Our descriptors in patch mode; others at the centre of the replicate-padded patch (angle 0).\n"
            << "Matching mAP: each reference patch matched to its nearest patch of a view, queries ranked by distance.\n"
            << "Reproduce: " << command << "\n";
  to_stderr.Restore();
  if (!a.json.empty()) {
    nlohmann::json held_names = nlohmann::json::array();
    for (const std::string& s : set.image_names) held_names.push_back(s);
    WriteJsonOutput(a.json,
                    {{"command", command}, {"patches", set.size()}, {"pairs", pairs.size()},
                     {"images", held_names}, {"results", results}},
                    a.force);
  }
  return kExitOk;
}

}  // namespace

void AddEvalPatchesCommand(CLI::App& eval, Action* action) {
  auto a = std::make_shared<EvalPatchesArgs>();
  CLI::App* cmd = eval.add_subcommand("patches", "Patch verification and matching mAP on held-out images");
  cmd->add_option("--images", a->images, "Image files or directories (default: DATA/yorkurban)");
  cmd->add_option("--data", a->data, "Dataset root (default: LOWVIS_DATA or ../shared/data)");
  cmd->add_option("--holdout-every", a->holdout_every,
                  "Use images 0, K, 2K, ... of the sorted list (the training hold-out; 0 = all)")
      ->capture_default_str();
  cmd->add_option("--descriptors", a->descriptors,
                  "Comma-separated descriptor names or table files (*.txt)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Mining seed")->capture_default_str();
  cmd->add_option("--views", a->views, "Warped views per image")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (0 = all)")->capture_default_str();
  cmd->add_option("--json", a->json, "Write {command, patches, pairs, images, results: [...]} to FILE or '-'");
  AddForceFlag(cmd, &a->force);
  cmd->callback([a, action] { *action = [a] { return RunEvalPatches(*a); }; });
}

}  // namespace lowvis::cli
