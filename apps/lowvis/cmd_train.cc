// lowvis train beblid|bad|hashsift: our open, reproducible training of the
// learned binary descriptors on patches mined from real images
// (lowvis_train; METHODS §1.9).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/timer.h"
#include "lowvis/features/learned/learned_tables.h"
#include "lowvis/train/patch_mining.h"
#include "lowvis/train/trainers.h"

namespace lowvis::cli {
namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

struct TrainArgs {
  std::string method;
  std::vector<std::string> images;
  int bits = 256;
  std::string out;
  uint64_t seed = 1;
  int pairs = 0;
  int threads = 0;
  bool force = false;
  int holdout_every = 5;
  int views = 3;
  int max_keypoints = 1500;
  int points_per_image = 800;
  int candidates = 0;
  int steps = 1500;
  double lr = 0;
  double gamma = 0;
  double hard_negatives = 0;
  int remine_every = 16;
  int threshold_steps = 1;
  double positive_weight = 0.5;
  bool youden = false;
  double tilt = 1.0;
  double perspective = 0.35;
  double rotation = 30;
  double max_angle = 25;
  double max_log_scale = 0.25;
  int negative_candidates = 256;
  double same_image_negatives = 0.5;
  std::string manifest;
  bool quiet = false;
};

std::string Command(const TrainArgs& a) {
  const TrainArgs d;  // the defaults: an option at its default is left out
  std::string c = "lowvis train " + a.method;
  c += " --images";
  for (const std::string& i : a.images) c += " " + i;
  c += " --bits " + std::to_string(a.bits) + " --out " + a.out + " --seed " + std::to_string(a.seed);
  if (a.pairs > 0) c += " --pairs " + std::to_string(a.pairs);
  c += " --holdout-every " + std::to_string(a.holdout_every) + " --views " + std::to_string(a.views) +
       " --max-keypoints " + std::to_string(a.max_keypoints) + " --points-per-image " +
       std::to_string(a.points_per_image);
  if (a.tilt != d.tilt) c += " --tilt " + Num(a.tilt);
  if (a.perspective != d.perspective) c += " --perspective " + Num(a.perspective);
  if (a.rotation != d.rotation) c += " --rotation " + Num(a.rotation);
  if (a.max_angle != d.max_angle) c += " --max-angle " + Num(a.max_angle);
  if (a.max_log_scale != d.max_log_scale) c += " --max-log-scale " + Num(a.max_log_scale);
  if (a.candidates > 0) c += " --candidates " + std::to_string(a.candidates);
  if (a.method == "beblid" && a.positive_weight != d.positive_weight)
    c += " --positive-weight " + Num(a.positive_weight);
  if (a.method == "beblid" && a.youden) c += " --youden";
  if (a.method == "beblid" && a.hard_negatives > 0) {
    c += " --hard-negatives " + Num(a.hard_negatives) + " --remine-every " + std::to_string(a.remine_every);
  }
  if (a.method == "beblid" && a.threshold_steps != d.threshold_steps)
    c += " --threshold-steps " + std::to_string(a.threshold_steps);
  if (a.method == "hashsift") c += " --steps " + std::to_string(a.steps);
  if (a.negative_candidates != d.negative_candidates)
    c += " --negative-candidates " + std::to_string(a.negative_candidates);
  if (a.same_image_negatives != d.same_image_negatives)  // beblid/bad only (RunTrain checks)
    c += " --same-image-negatives " + Num(a.same_image_negatives);
  if (a.lr > 0) c += " --lr " + Num(a.lr);
  if (a.gamma > 0) c += " --gamma " + Num(a.gamma);
  return c;
}

nlohmann::json ScoresJson(const PatchScores& s) {
  return {{"fpr95", s.fpr95},
          {"verification_ap", s.verification_ap},
          {"matching_map", s.matching_map},
          {"positives", s.positives},
          {"negatives", s.negatives},
          {"groups", s.groups}};
}

int RunTrain(const TrainArgs& a) {
  if (a.bits != 256 && a.bits != 512)
    throw UsageError("--bits: expected 256 or 512, got " + std::to_string(a.bits));
  if (a.holdout_every == 1 || a.holdout_every < 0)
    throw UsageError("--holdout-every: expected 0 (none) or >= 2");
  if (a.method == "hashsift" && a.same_image_negatives != TrainArgs().same_image_negatives) {
    throw UsageError(
        "--same-image-negatives: applies to beblid and bad only (HashSIFT draws its negative pool "
        "from every image), got " +
        Num(a.same_image_negatives) + " for hashsift");
  }
  if (!a.force && std::filesystem::exists(a.out)) {
    throw IoError(a.out, "exists (use --force to replace it)");
  }
  // The hold-out runs over each directory's sorted images, and over the
  // image files given one by one (sorted) as one more group, so that adding
  // inputs never changes which images of a directory are held out (`eval
  // matching` builds its synthetic set from YorkUrban images 0, 5, 10, ...).
  std::vector<std::vector<std::string>> groups;
  std::vector<std::string> files;
  for (const std::string& p : a.images) {
    if (std::filesystem::is_directory(p)) {
      groups.push_back(ListImages({p}));
    } else {
      files.push_back(p);
    }
  }
  if (!files.empty()) groups.push_back(ListImages(files));
  std::vector<std::string> train, held;
  for (const std::vector<std::string>& g : groups) {
    for (size_t i = 0; i < g.size(); ++i) {
      (a.holdout_every > 0 && i % static_cast<size_t>(a.holdout_every) == 0 ? held : train).push_back(g[i]);
    }
  }
  if (train.empty() && held.empty()) throw IoError(a.images.front(), "no images found");
  if (train.empty()) throw UsageError("no training images left after the hold-out");
  MiningOptions m;
  m.views = a.views;
  m.max_keypoints = a.max_keypoints;
  m.max_points_per_image = a.points_per_image;
  m.max_tilt = a.tilt;
  m.max_perspective = a.perspective;
  m.max_rotation_deg = a.rotation;
  m.max_angle_deg = a.max_angle;
  m.max_log_scale = a.max_log_scale;
  m.threads = a.threads;
  Timer total;
  std::cerr << "Mining patches from " << train.size() << " training images (" << held.size()
            << " held out) ...\n";
  const PatchSet train_set = MinePatches(train, a.seed, m);
  PatchSet val_set;
  if (!held.empty()) val_set = MinePatches(held, a.seed + 1000, m);
  std::cerr << "  " << train_set.size() << " training patches, " << val_set.size() << " held-out patches ("
            << Num(total.ElapsedMs() / 1000.0) << " s)\n";
  TrainingOptions o;
  o.bits = a.bits;
  o.seed = a.seed;
  o.threads = a.threads;
  o.progress = !a.quiet;
  if (a.candidates > 0) o.candidate_pairs = a.candidates;
  if (a.gamma > 0) o.gamma = a.gamma;
  o.hard_negatives = a.hard_negatives;
  o.remine_every = a.remine_every;
  o.threshold_steps = a.threshold_steps;
  o.positive_weight = a.positive_weight;
  o.youden = a.youden;
  o.steps = a.steps;
  o.negative_candidates = a.negative_candidates;
  o.same_image_negatives = a.same_image_negatives;
  TrainingLog log;
  std::string text;
  const PatchSet* val = held.empty() ? nullptr : &val_set;
  const std::string name = a.method + "-" + std::to_string(a.bits);
  const std::string command = Command(a);
  if (a.method == "hashsift") {
    if (a.pairs > 0) o.batch = a.pairs;
    o.lr = a.lr > 0 ? a.lr : 0.003;
    const HashSiftTable t = TrainHashSift(train_set, val, o, &log);
    text = FormatHashSiftTable(t, "Trained by: " + command);
  } else {
    if (a.lr > 0) o.lr = a.lr;
    BoxTable t;
    if (a.method == "beblid") {
      if (a.pairs > 0) o.pairs = a.pairs;
      t = TrainBeblid(train_set, val, o, &log);
    } else {
      if (a.pairs > 0) o.triplets = a.pairs;
      t = TrainBad(train_set, val, o, &log);
    }
    text = FormatBoxTable(t, "Trained by: " + command);
  }
  WriteTextOutput(a.out, text, a.force);
  const double seconds = total.ElapsedMs() / 1000.0;
  std::cout << name << ": wrote " << a.out << " in " << Num(seconds) << " s (training " << Num(log.seconds)
            << " s)\n";
  nlohmann::json history = nlohmann::json::array();
  for (const auto& [it, s] : log.validation) {
    nlohmann::json e = ScoresJson(s);
    e["iteration"] = it;
    history.push_back(e);
  }
  if (!log.validation.empty()) {
    const PatchScores& s = log.validation.back().second;
    std::cout << "Held-out validation (" << held.size() << " images): FPR95 " << Num(s.fpr95)
              << ", verification AP " << Num(s.verification_ap) << ", matching mAP " << Num(s.matching_map)
              << "\n";
  }
  std::cout << "Reproduce: " << command << "\n";
  if (!a.manifest.empty()) {
    nlohmann::json manifest = nlohmann::json::object();
    if (std::filesystem::exists(a.manifest)) {
      std::ifstream in(a.manifest);
      try {
        manifest = nlohmann::json::parse(in);
      } catch (const std::exception& e) {
        throw IoError(a.manifest, std::string("not valid JSON: ") + e.what());
      }
    }
    nlohmann::json names_train = nlohmann::json::array(), names_held = nlohmann::json::array();
    for (const std::string& s : train_set.image_names) names_train.push_back(s);
    for (const std::string& s : val_set.image_names) names_held.push_back(s);
    nlohmann::json entry = {{"command", command},
                            {"seed", a.seed},
                            {"file", std::filesystem::path(a.out).filename().string()},
                            {"train_images", names_train},
                            {"held_out_images", names_held},
                            {"train_patches", train_set.size()},
                            {"held_out_patches", val_set.size()},
                            {"training_seconds", log.seconds},
                            {"total_seconds", seconds},
                            {"threads", a.threads},
                            {"validation_history", history}};
    if (!log.validation.empty()) entry["validation"] = ScoresJson(log.validation.back().second);
    manifest["format"] = "lowvis descriptor manifest 1";
    manifest["tables"][name] = entry;
    WriteTextOutput(a.manifest, manifest.dump(2) + "\n", true);
  }
  return kExitOk;
}

}  // namespace

void AddTrainCommand(CLI::App& app, Action* action) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand("train", "Train BEBLID, BAD or HashSIFT on patches mined from images");
  cmd->add_option("METHOD", a->method, "beblid, bad or hashsift")
      ->required()
      ->check(CLI::IsMember({"beblid", "bad", "hashsift"}));
  cmd->add_option("--images", a->images, "Image files or directories (searched recursively)")->required();
  cmd->add_option("--bits", a->bits, "Descriptor length")
      ->check(CLI::IsMember({256, 512}))
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output table file (data/descriptors format)")->required();
  cmd->add_option("--seed", a->seed, "Seed of every random choice")->capture_default_str();
  cmd->add_option("--pairs",
                  a->pairs,
                  "BEBLID: positive pairs (plus 4x negatives, default 12000); BAD: triplets per bit "
                  "(default 10000); HashSIFT: triplets per step (default 256)");
  cmd->add_option("--threads", a->threads, "Threads (0 = all)")->capture_default_str();
  cmd->add_option("--holdout-every",
                  a->holdout_every,
                  "Hold out images 0, K, 2K, ... of each directory's sorted list (and of the sorted "
                  "image files given one by one) for validation (0 = none)")
      ->capture_default_str();
  cmd->add_option("--views", a->views, "Warped views per image")->capture_default_str();
  cmd->add_option("--max-keypoints", a->max_keypoints, "ORB keypoints per view")->capture_default_str();
  cmd->add_option("--points-per-image", a->points_per_image, "Reference keypoints kept per image")
      ->capture_default_str();
  cmd->add_option(
      "--candidates", a->candidates, "BEBLID/BAD: random point pairs per bit (x box sizes; default 100)");
  cmd->add_option("--steps", a->steps, "HashSIFT: gradient steps")->capture_default_str();
  cmd->add_option("--lr", a->lr, "BAD: softplus slope (0.04); HashSIFT: Adam step (0.003)");
  cmd->add_option("--gamma", a->gamma, "BEBLID: shared weak-learner weight (default 2.8 / bits)");
  cmd->add_option("--hard-negatives",
                  a->hard_negatives,
                  "BEBLID: fraction of the negatives re-mined as the hardest of --negative-candidates under "
                  "the descriptor so far")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--positive-weight",
                  a->positive_weight,
                  "BEBLID: share of the initial pair weight on the positives (0.5 = balanced; 0.2 = the "
                  "paper's matching models)")
      ->check(CLI::Range(0.01, 0.99))
      ->capture_default_str();
  cmd->add_flag("--youden",
                a->youden,
                "BEBLID: select each weak learner by Youden's index (TPR - FPR with the weights normalised "
                "per class) instead of the weighted accuracy");
  cmd->add_option("--remine-every", a->remine_every, "BEBLID: bits between re-minings of the hard negatives")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--threshold-steps",
                  a->threshold_steps,
                  "BEBLID: weak-learner thresholds per gray level of the box-mean difference (BAD uses 10)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--tilt",
                  a->tilt,
                  "Mining: largest affine tilt of the warps (2 = 60 degrees out of plane; 1 = none)")
      ->check(CLI::Range(1.0, 8.0))
      ->capture_default_str();
  cmd->add_option("--perspective", a->perspective, "Mining: largest foreshortening |h31|,|h32| x half size")
      ->check(CLI::Range(0.0, 0.95))
      ->capture_default_str();
  cmd->add_option("--rotation", a->rotation, "Mining: largest in-plane rotation (degrees)")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  cmd->add_option(
         "--negative-candidates",
         a->negative_candidates,
         "Random negatives per anchor of which the hardest under the descriptor so far is taken (BAD, "
         "HashSIFT, and BEBLID's re-mining)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--same-image-negatives",
                  a->same_image_negatives,
                  "BEBLID/BAD: share of the random negatives (and of each hard-negative pool) drawn from "
                  "the anchor's own image; the rest from any image")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option(
         "--max-angle",
         a->max_angle,
         "Mining: largest orientation error (degrees, against the homography's prediction) of a view "
         "keypoint taken as the same point")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  cmd->add_option(
         "--max-log-scale",
         a->max_log_scale,
         "Mining: largest |log(size ratio / the homography's ratio)| of a view keypoint taken as the same "
         "point")
      ->check(CLI::Range(0.0, 2.0))
      ->capture_default_str();
  cmd->add_option("--manifest", a->manifest, "Record command, seed, inputs and scores in this JSON manifest");
  cmd->add_flag("--quiet", a->quiet, "No progress bar");
  AddForceFlag(cmd, &a->force);
  cmd->callback([a, action] { *action = [a] { return RunTrain(*a); }; });
}

}  // namespace lowvis::cli
