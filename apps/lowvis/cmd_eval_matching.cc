// lowvis eval matching: the image-pair matching tables of the descriptor
// papers (MMA, matching score, mAP, homography accuracy, inliers, time) on
// Oxford graf, the HPatches samples and synthetic sequences of real images.
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/matching_runs.h"
#include "lowvis/eval/plot.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/sequences.h"
#include "lowvis/eval/yorkurban.h"
#include "lowvis/features/learned/learned_descriptor.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct EvalMatchingArgs {
  std::string data;
  std::vector<std::string> sequences = {"graf", "hpatches", "synthetic"};
  std::vector<std::string> descriptors = {"orb",     "brief",    "brisk",        "akaze",       "sift",
                                          "sift@orb", "beblid-256", "beblid-512", "bad-256", "bad-512",
                                          "hashsift-256", "hashsift-512"};
  int max = 2000;
  float ratio = 0.8f;
  bool mutual = false;  // mutual nearest neighbours instead of the ratio test
  int synthetic_count = 8;
  uint64_t seed = 1;
  std::string json;
  std::string plot;
  bool force = false;
};

struct PairSet {
  std::string name;
  std::vector<HomographyPair> pairs;
};

// Synthetic sequences (in memory) from YorkUrban images 0, 5, 10, ...: the
// images held out of descriptor training (`lowvis train --holdout-every 5`,
// data/descriptors/MANIFEST.json), so learned descriptors are not tested on
// their training images.
std::vector<HomographyPair> SyntheticPairs(const std::string& root, int count, uint64_t seed) {
  const YorkUrbanDataset york = LoadYorkUrban(RequireDataset("yorkurban", root));
  std::vector<HomographyPair> pairs;
  if (york.images.empty() || count <= 0) return pairs;
  const size_t n = std::min<size_t>(static_cast<size_t>(count), (york.images.size() + 4) / 5);
  for (size_t i = 0; i < n; ++i) {
    const YorkUrbanImage& im = york.images[i * 5];
    const cv::Mat gray = ToGray8(ReadImage(im.image_path), im.image_path);
    const Sequence seq = MakeSequence(gray, seed * 1000003ULL + i);
    for (size_t k = 1; k < seq.images.size(); ++k) {
      pairs.push_back({"syn_" + im.name + " 1-" + std::to_string(k + 1), seq.images[0], seq.images[k], seq.H[k]});
    }
  }
  return pairs;
}

PairSet LoadSet(const std::string& name, const EvalMatchingArgs& args) {
  if (name == "graf") return {name, LoadOxfordPairs(RequireDataset("oxford_graf", args.data))};
  if (name == "hpatches") {
    return {name, LoadHPatchesPairs((fs::path(RequireDataset("hpatches_samples", args.data)) / "imgs").string())};
  }
  if (name == "synthetic") return {name, SyntheticPairs(args.data, args.synthetic_count, args.seed)};
  std::error_code ec;
  if (fs::is_directory(name, ec)) return {Stem(name), LoadHPatchesPairs(name)};
  throw UsageError("--sequences: expected graf, hpatches, synthetic or a directory of HPatches-layout "
                   "sequences, got '" + name + "'");
}

// A descriptor given as a table file (lowvis train output, "*.txt"), for
// evaluating a freshly trained table without rebuilding.
bool IsTableFile(const std::string& name) {
  return name.size() > 4 && name.compare(name.size() - 4, 4, ".txt") == 0;
}

// "NAME" or "NAME@DETECTOR".
std::pair<std::string, std::string> SplitMethod(const std::string& m) {
  if (m.find('@') != std::string::npos) return SplitDetectorSuffix(m);
  return {m, IsTableFile(m) ? std::string("orb") : DefaultDetectorFor(m)};
}


std::unique_ptr<DescriptorExtractor> MakeExtractor(const std::string& desc, const std::string& det) {
  if (!IsTableFile(desc)) return CreateDescriptorExtractor(desc, det);  // the detector's patch scale
  LearnedDescriptorOptions o;
  o.patch_scale = DefaultPatchScale(det);
  return LoadLearnedDescriptor(desc, o);
}

std::string Pct(double v) { return FormatDouble(100.0 * v, 1); }

// One descriptor's per-pair MMA at the correct-match threshold.
struct PerPairMma {
  std::string descriptor, detector;
  std::vector<double> mma;
};

constexpr double kMarginConfidence = 0.95;
constexpr int kMarginResamples = 20000;

// A signed figure with 3 decimals; a value that rounds to zero prints as +0.000.
std::string Signed(double v) {
  const std::string t = FormatDouble(v, 3);
  return t[0] == '-' ? t : "+" + t;
}

// The margin of every descriptor over ORB (orb@orb) at MMA@3 with its paired
// bootstrap interval, as a Markdown section; JSON entries into `json` (by
// descriptor@detector). Empty when orb@orb was not evaluated.
std::string MarginTable(const std::vector<PerPairMma>& runs, const std::string& title, nlohmann::json* json) {
  const auto orb = std::find_if(runs.begin(), runs.end(), [](const PerPairMma& r) {
    return r.descriptor == "orb" && r.detector == "orb";
  });
  if (orb == runs.end() || orb->mma.empty()) return "";
  MarkdownTable table({"descriptor", "detector", "MMA@3 margin over ORB", "95 % interval"});
  for (const PerPairMma& r : runs) {
    if (&r == &*orb) continue;
    const MarginInterval m = PairedBootstrapMargin(r.mma, orb->mma, kMarginConfidence, kMarginResamples, 1);
    table.AddRow(
        {r.descriptor, r.detector, Signed(m.margin), "[" + Signed(m.lo) + ", " + Signed(m.hi) + "]"});
    (*json)[r.descriptor + "@" + r.detector] = {{"pairs", m.pairs},
                                                {"margin", m.margin},
                                                {"lo", m.lo},
                                                {"hi", m.hi},
                                                {"confidence", kMarginConfidence}};
  }
  return "#### " + title + ": margin over ORB at MMA@3 (" + std::to_string(orb->mma.size()) +
         " pairs; mean of the per-pair differences, 95 % paired bootstrap interval over the pairs, " +
         std::to_string(kMarginResamples) + " resamples)\n\n" + table.ToString() + "\n";
}

int RunEvalMatching(const EvalMatchingArgs& args) {
  if (args.max <= 0) throw UsageError("--max: expected > 0, got " + std::to_string(args.max));
  const std::vector<std::string> descriptor_names = DescriptorExtractorNames();
  const std::vector<std::string> detector_names = KeypointDetectorNames();
  for (const std::string& m : args.descriptors) {
    const auto [desc, det] = SplitMethod(m);
    if (IsTableFile(desc)) {
      if (!fs::exists(desc)) throw IoError(desc, "no such table file");
    } else if (std::find(descriptor_names.begin(), descriptor_names.end(), desc) == descriptor_names.end()) {
      throw UsageError("--descriptors: unknown descriptor '" + desc + "'");
    }
    if (std::find(detector_names.begin(), detector_names.end(), det) == detector_names.end()) {
      throw UsageError("--descriptors: unknown detector '" + det + "' in '" + m + "'");
    }
  }
  if (!args.plot.empty()) EnsureDirectory(args.plot);
  cv::setNumThreads(1);
  StdoutToStderr to_stderr(args.json == "-");
  MatchOptions match;
  if (args.mutual) {
    match.mutual = true;
  } else {
    match.ratio = args.ratio;
  }
  const HomographyOptions hopts;  // USAC, 3 px
  const MatchingMetricOptions metrics;
  nlohmann::json results = nlohmann::json::array();
  nlohmann::json margins = nlohmann::json::object();
  std::ostringstream report;
  // Per-pair MMA@3 of every descriptor, pooled over the sets of real images
  // (all but the synthetic one) for the margins the descriptor papers quote.
  std::vector<PerPairMma> real_runs;
  std::vector<std::string> real_sets;
  size_t correct_index = 0;
  for (size_t t = 0; t < metrics.thresholds_px.size(); ++t) {
    if (metrics.thresholds_px[t] == metrics.correct_px) correct_index = t;
  }
  for (const std::string& set_name : args.sequences) {
    const PairSet set = LoadSet(set_name, args);
    if (set.pairs.empty()) {
      std::cerr << "lowvis: " << set_name << ": no pairs with ground truth, skipped\n";
      continue;
    }
    MarkdownTable table({"descriptor", "detector", "keypoints", "matches", "correct", "MMA@1", "MMA@3",
                         "MMA@5", "MMA@10", "MS %", "mAP %", "H@1", "H@3", "H@5", "inliers", "ms/img"});
    PlotSpec plot;
    plot.title = "MMA, " + set.name + " (" + std::to_string(set.pairs.size()) + " pairs)";
    plot.x_label = "threshold (px)";
    plot.y_label = "mean matching accuracy";
    plot.y_min = 0;
    plot.y_max = 1;
    std::vector<PerPairMma> set_runs;
    for (const std::string& m : args.descriptors) {
      const auto [desc, det] = SplitMethod(m);
      const auto detector = CreateKeypointDetector(det, args.max);
      const auto extractor = MakeExtractor(desc, det);
      std::vector<PairMatchingResult> per_pair;
      for (const HomographyPair& p : set.pairs) {
        per_pair.push_back(EvaluateImagePair(*detector, *extractor, p, match, hopts, metrics));
      }
      const MatchingSummary s = SummarizeMatching(per_pair, metrics);
      PerPairMma run{desc, det, {}};
      for (const PairMatchingResult& r : per_pair) run.mma.push_back(r.mma[correct_index]);
      set_runs.push_back(run);
      table.AddRow({desc, det, FormatDouble(s.keypoints, 0), FormatDouble(s.matches, 0),
                    FormatDouble(s.correct, 0), Pct(s.mma[0]), Pct(s.mma[2]), Pct(s.mma[4]), Pct(s.mma[9]),
                    Pct(s.matching_score), Pct(s.map), Pct(s.homography_acc[0]), Pct(s.homography_acc[1]),
                    Pct(s.homography_acc[2]), FormatDouble(s.inliers, 0), FormatDouble(s.ms_per_image, 1)});
      PlotSeries series;
      series.name = desc + "@" + det;
      for (size_t t = 0; t < metrics.thresholds_px.size(); ++t) {
        series.x.push_back(metrics.thresholds_px[t]);
        series.y.push_back(s.mma[t]);
      }
      plot.series.push_back(series);
      nlohmann::json pairs_json = nlohmann::json::array();
      for (const PairMatchingResult& r : per_pair) {
        pairs_json.push_back({{"pair", r.name}, {"keypoints", {r.keypoints1, r.keypoints2}}, {"matches", r.matches},
                              {"correct", r.correct}, {"inliers", r.inliers}, {"ap", r.ap},
                              {"corner_error_px", std::isfinite(r.corner_error_px) ? nlohmann::json(r.corner_error_px)
                                                                                    : nlohmann::json()},
                              {"ms", r.ms}});
      }
      results.push_back({{"set", set.name}, {"descriptor", desc}, {"detector", det}, {"pairs", s.pairs},
                         {"keypoints", s.keypoints}, {"matches", s.matches}, {"correct", s.correct},
                         {"mma_thresholds_px", metrics.thresholds_px}, {"mma", s.mma},
                         {"matching_score", s.matching_score}, {"map", s.map},
                         {"homography_thresholds_px", metrics.corner_thresholds_px},
                         {"homography_accuracy", s.homography_acc}, {"inliers", s.inliers},
                         {"ms_per_image", s.ms_per_image}, {"per_pair", pairs_json}});
      std::cerr << "  " << set.name << " " << desc << "@" << det << ": done\n";
    }
    report << "### " << set.name << " (" << set.pairs.size() << " pairs, " << args.max
           << " keypoints, " << (args.mutual ? std::string("mutual NN") : "ratio " + FormatDouble(args.ratio, 2))
           << ")\n\n" << table.ToString() << "\n";
    nlohmann::json set_margins = nlohmann::json::object();
    report << MarginTable(set_runs, set.name, &set_margins);
    if (!set_margins.empty()) margins[set.name] = set_margins;
    if (set_name != "synthetic") {
      real_sets.push_back(set.name);
      if (real_runs.empty()) {
        real_runs = set_runs;
      } else {
        for (size_t k = 0; k < real_runs.size(); ++k) {
          real_runs[k].mma.insert(real_runs[k].mma.end(), set_runs[k].mma.begin(), set_runs[k].mma.end());
        }
      }
    }
    if (!args.plot.empty()) {
      const std::string file = (fs::path(args.plot) / ("mma_" + set.name + ".png")).string();
      WriteImageOutput(file, RenderLinePlot(plot), args.force);
      report << "Plot: " << file << "\n\n";
    }
  }
  if (real_sets.size() > 1) {
    std::string joined;
    for (const std::string& n : real_sets) joined += (joined.empty() ? "" : " + ") + n;
    nlohmann::json pooled = nlohmann::json::object();
    report << MarginTable(real_runs, "all real pairs (" + joined + ")", &pooled);
    if (!pooled.empty()) margins["real"] = pooled;
  }
  std::string command = "lowvis eval matching";
  if (!args.data.empty()) command += " --data " + args.data;
  if (args.mutual) command += " --mutual";
  if (!args.mutual && args.ratio != 0.8f) command += " --ratio " + FormatDouble(args.ratio, 2);
  if (args.max != 2000) command += " --max " + std::to_string(args.max);
  const EvalMatchingArgs defaults;
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const std::string& x : v) out += (out.empty() ? "" : ",") + x;
    return out;
  };
  if (args.sequences != defaults.sequences) command += " --sequences " + join(args.sequences);
  if (args.descriptors != defaults.descriptors) command += " --descriptors " + join(args.descriptors);
  if (args.synthetic_count != defaults.synthetic_count)
    command += " --synthetic-count " + std::to_string(args.synthetic_count);
  if (args.seed != defaults.seed) command += " --seed " + std::to_string(args.seed);
  std::cout << "MMA, MS, mAP and H@t in %; a match is correct below 3 px (MMA@t: below t px); H@t: corner "
               "error <= t px (HPatches homography protocol); ms/img: detect + describe + match per image, "
               "1 thread.\n\n"
            << report.str() << "Reproduce: " << command << "\n";
  to_stderr.Restore();
  if (!args.json.empty())
    WriteJsonOutput(args.json,
                    {{"command", command}, {"results", results}, {"margins_over_orb_mma3", margins}},
                    args.force);
  return kExitOk;
}

}  // namespace

void AddEvalMatchingCommand(CLI::App& eval, Action* action) {
  auto args = std::make_shared<EvalMatchingArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "matching", "MMA, matching score, mAP and homography accuracy on image pairs with ground truth");
  cmd->add_option("--data", args->data, "Dataset root (default: $LOWVIS_DATA or ../shared/data)");
  cmd->add_option("--sequences", args->sequences,
                  "Sets: graf, hpatches, synthetic, or directories of HPatches-layout sequences")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--descriptors", args->descriptors, "Descriptors, each NAME or NAME@DETECTOR; NAME may be a table file (*.txt) of lowvis train")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--max", args->max, "Maximum keypoints per image")->capture_default_str();
  CLI::Option* ratio = cmd->add_option("--ratio", args->ratio, "Lowe ratio test (default matching)")
                           ->check(CLI::Range(0.0f, 1.0f))
                           ->capture_default_str();
  cmd->add_flag("--mutual", args->mutual, "Mutual nearest neighbours instead of the ratio test")->excludes(ratio);
  cmd->add_option("--synthetic-count", args->synthetic_count,
                  "YorkUrban images for the synthetic set (images 0, 5, 10, ...: held out of descriptor training)")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the synthetic sequences")->capture_default_str();
  cmd->add_option("--json", args->json, "Write {command, results: [...]} to FILE or '-'");
  cmd->add_option("--plot", args->plot, "Write the MMA curves per set as PNG into DIR");
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunEvalMatching(*args); }; });
}

}  // namespace lowvis::cli
