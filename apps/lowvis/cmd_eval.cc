// lowvis eval lines: accuracy (YorkUrban protocol) and repeatability of every
// line detector.
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/baselines/line_baselines.h"
#include "lowvis/core/image.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/line_runs.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/yorkurban.h"

namespace lowvis::cli {
namespace {

struct EvalArgs {
  std::string data;
  std::string json;
  uint64_t seed = 7;
  bool force = false;
};

int RunEvalLines(const EvalArgs& args) {
  cv::setNumThreads(1);
  // With "--json -" the report and library diagnostics go to stderr.
  StdoutToStderr to_stderr(args.json == "-");
  const std::string york = RequireDataset("yorkurban", args.data);
  const YorkUrbanDataset dataset = LoadYorkUrban(york);
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (const auto& im : dataset.images) {
    images.push_back(ToGray8(ReadImage(im.image_path, cv::IMREAD_GRAYSCALE), im.image_path));
    names.push_back(im.name);
  }
  // Pair sets for repeatability; real sequences are used where present.
  std::vector<std::pair<std::string, std::vector<HomographyPair>>> pair_sets;
  pair_sets.emplace_back("yorkurban-synthetic", MakeSyntheticPairs(images, names, args.seed, 0.15));
  const std::string root = args.data.empty() ? DataRoot() : args.data;
  const std::string graf = (std::filesystem::path(root) / "oxford_graf").string();
  if (std::filesystem::exists(graf)) pair_sets.emplace_back("oxford_graf", LoadOxfordPairs(graf));
  else std::cerr << "eval lines: " << graf << " absent, skipped\n";
  const std::string hp = (std::filesystem::path(root) / "hpatches_samples" / "imgs").string();
  if (std::filesystem::exists(hp)) pair_sets.emplace_back("hpatches_samples", LoadHPatchesPairs(hp));
  else std::cerr << "eval lines: " << hp << " absent, skipped\n";

  MarkdownTable acc({"detector", "precision", "recall", "F", "IoU", "segments/image"});
  std::vector<std::string> rep_header = {"detector"};
  for (const auto& [set, pairs] : pair_sets) {
    rep_header.push_back(set + " Rep-3");
    rep_header.push_back(set + " Rep-5");
    rep_header.push_back(set + " LE-5");
  }
  MarkdownTable rep(rep_header);
  MarkdownTable rep_orth(rep_header);
  std::vector<std::string> len_header = {"detector"};
  for (const auto& [set, pairs] : pair_sets) {
    len_header.push_back(set + " Rep-3");
    len_header.push_back(set + " Rep-5");
  }
  MarkdownTable rep_len(len_header);
  nlohmann::json results = nlohmann::json::array();
  for (const std::string& name : LineDetectorNames()) {
    std::cerr << "eval lines: " << name << "\n";
    auto detector = CreateLineDetector(name);
    std::vector<LineDetectionScores> per_image;
    double count = 0;
    Segments segments;
    for (size_t i = 0; i < images.size(); ++i) {
      detector->Detect(images[i], &segments);
      count += static_cast<double>(segments.size());
      per_image.push_back(ScoreLineDetection(segments, GroundTruthSegments(dataset.images[i])));
    }
    const LineDetectionScores mean = MeanScores(per_image);
    acc.AddRow({name, FormatDouble(mean.precision, 3), FormatDouble(mean.recall, 3),
                FormatDouble(mean.f_score, 3), FormatDouble(mean.iou, 3),
                FormatDouble(count / static_cast<double>(images.size()), 1)});
    nlohmann::json entry = {{"detector", name}, {"yorkurban", ToJson(mean)}};
    std::vector<std::string> row = {name}, row_orth = {name}, row_len = {name};
    for (const auto& [set, pairs] : pair_sets) {
      const RepeatabilityScores r = EvaluateRepeatability(*detector, pairs);
      entry["repeatability"][set] = ToJson(r);
      entry["repeatability"][set]["pairs"] = pairs.size();
      row.push_back(FormatDouble(r.repeatability_structural[0], 3));
      row.push_back(FormatDouble(r.repeatability_structural[1], 3));
      row.push_back(FormatDouble(r.localization_error_structural[1], 2));
      row_orth.push_back(FormatDouble(r.repeatability_orthogonal[0], 3));
      row_orth.push_back(FormatDouble(r.repeatability_orthogonal[1], 3));
      row_orth.push_back(FormatDouble(r.localization_error_orthogonal[1], 2));
      row_len.push_back(FormatDouble(r.repeatability_length[0], 3));
      row_len.push_back(FormatDouble(r.repeatability_length[1], 3));
    }
    rep.AddRow(row);
    rep_orth.AddRow(row_orth);
    rep_len.AddRow(row_len);
    results.push_back(std::move(entry));
  }
  std::string command = "lowvis eval lines";
  if (!args.data.empty()) command += " --data " + args.data;
  if (args.seed != 7) command += " --seed " + std::to_string(args.seed);
  std::cout << "### YorkUrban (" << images.size()
            << " images), length-weighted, 1 px / 5 deg / 75 % coverage\n\n"
            << acc.ToString() << "\n### Repeatability, structural distance (eps 3 and 5 px)\n\n"
            << rep.ToString() << "\n### Repeatability, orthogonal distance with overlap\n\n"
            << rep_orth.ToString()
            << "\n### Repeatability, length-based (ELSED paper, Sec. 4): covered length / total length\n\n"
            << rep_len.ToString() << "\nReproduce: " << command << "\n";
  to_stderr.Restore();
  if (!args.json.empty()) {
    WriteJsonOutput(args.json, {{"command", command}, {"results", results}}, args.force);
  }
  return kExitOk;
}

}  // namespace

void AddEvalLinesCommand(CLI::App& eval, Action* action) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* lines = eval.add_subcommand(
      "lines", "YorkUrban precision/recall/F/IoU and repeatability under homographies");
  lines->add_option("--data", args->data, "Dataset root (default: $LOWVIS_DATA or ../shared/data)");
  lines->add_option("--json", args->json, "Write {command, results: [...]} to FILE or '-'");
  lines->add_option("--seed", args->seed, "Seed of the synthetic homographies")->capture_default_str();
  AddForceFlag(lines, &args->force);
  lines->callback([args, action] { *action = [args] { return RunEvalLines(*args); }; });
}

}  // namespace lowvis::cli
