// lowvis place ...: visual place recognition. `place metrics` computes every
// VPR metric of a similarity matrix computed elsewhere.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/place_datasets.h"
#include "lowvis/eval/plot.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/vpr_metrics.h"
#include "lowvis/place/global_descriptor.h"
#include "lowvis/place/sequence_matching.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct PlaceMetricsArgs {
  std::string scores;
  std::string gt;
  std::string json;
  bool force = false;
};

// The metric keys of `place metrics --json` (also each row of `place eval --json`).
nlohmann::json MetricsJson(const PlaceMetrics& m) {
  return {{"recall_at", {{"1", m.recall_at_1}, {"5", m.recall_at_5}, {"10", m.recall_at_10}, {"20", m.recall_at_20}}},
          {"auc_pr_vprbench", m.auc_pr_vprbench},
          {"extended_precision", m.extended_precision},
          {"r_at_100p_vprbench", m.r_at_100p_vprbench},
          {"auc_pr_tutorial_single", m.auc_pr_tutorial_single},
          {"r_at_100p_tutorial_single", m.r_at_100p_tutorial_single},
          {"auc_pr_tutorial_multi", m.auc_pr_tutorial_multi},
          {"r_at_100p_tutorial_multi", m.r_at_100p_tutorial_multi},
          {"auc_pr_exact_single", m.auc_pr_exact_single},
          {"r_at_100p_exact_single", m.r_at_100p_exact_single}};
}

int RunPlaceMetrics(const PlaceMetricsArgs& args) {
  const SimilarityMatrix S = ReadSimilarityCsv(args.scores);
  const PlaceGroundTruth gt = ReadPlaceGroundTruthCsv(args.gt);
  if (gt.size() != static_cast<size_t>(S.queries)) {
    throw IoError(args.gt, std::to_string(gt.size()) + " queries, but " + args.scores + " has " +
                               std::to_string(S.queries) + " rows");
  }
  const PlaceMetrics m = ComputePlaceMetrics(S, gt);
  StdoutToStderr to_stderr(args.json == "-");
  MarkdownTable t({"metric", "convention", "value"});
  auto row = [&](const std::string& name, const std::string& conv, double v) {
    t.AddRow({name, conv, FormatDouble(v, 4)});
  };
  row("R@1", "Recall@N", m.recall_at_1);
  row("R@5", "Recall@N", m.recall_at_5);
  row("R@10", "Recall@N", m.recall_at_10);
  row("R@20", "Recall@N", m.recall_at_20);
  row("AUC-PR", "VPR-Bench (top-1, sklearn)", m.auc_pr_vprbench);
  row("extended precision", "VPR-Bench", m.extended_precision);
  row("R@100P", "VPR-Bench", m.r_at_100p_vprbench);
  row("AUC-PR", "VPR_Tutorial single, 100 thresholds", m.auc_pr_tutorial_single);
  row("R@100P", "VPR_Tutorial single, 100 thresholds", m.r_at_100p_tutorial_single);
  row("AUC-PR", "VPR_Tutorial multi, 100 thresholds", m.auc_pr_tutorial_multi);
  row("R@100P", "VPR_Tutorial multi, 100 thresholds", m.r_at_100p_tutorial_multi);
  row("AUC-PR", "single, every threshold (exact)", m.auc_pr_exact_single);
  row("R@100P", "single, every threshold (exact)", m.r_at_100p_exact_single);
  std::cout << S.queries << " queries x " << S.references << " references\n\n" << t.ToString()
            << "\nReproduce: lowvis place metrics --scores " << args.scores << " --gt " << args.gt << "\n";
  to_stderr.Restore();
  if (!args.json.empty()) {
    WriteJsonOutput(args.json, MetricsJson(m), args.force);
  }
  return kExitOk;
}

struct PlaceEvalArgs {
  std::string dataset;
  std::string layout = "vprbench";
  std::string query = "query";
  std::string ref = "ref";
  std::vector<std::string> descriptors = {"hog", "hog-128x64", "gist", "gist-4x8", "sad"};
  int sequence = 0;
  std::vector<double> velocities = {0.8, 1.25, 5};  // min, max, steps
  int tolerance = 0;
  std::string json;
  std::string plot;
  bool force = false;
};


// Median time (ms) of one query against `n` references (rows of `refs` tiled).
double QueryTimeMs(const cv::Mat& query, const cv::Mat& refs, int n, GlobalSimilarity kind) {
  cv::Mat tiled(n, refs.cols, CV_32F);
  for (int i = 0; i < n; ++i) refs.row(i % refs.rows).copyTo(tiled.row(i));
  std::vector<double> ms;
  for (int rep = 0; rep < 5; ++rep) {
    Timer t;
    const SimilarityMatrix S = ComputeSimilarity(query, tiled, kind);
    ms.push_back(t.ElapsedMs());
    if (S.values.empty()) break;
  }
  return Summarize(ms).median;
}

int RunPlaceEval(const PlaceEvalArgs& args) {
  if (args.sequence < 0) throw UsageError("--sequence: expected >= 0, got " + std::to_string(args.sequence));
  if (args.velocities.size() != 3 || !(args.velocities[0] > 0) || args.velocities[1] < args.velocities[0] ||
      args.velocities[2] < 1 || args.velocities[2] != static_cast<int>(args.velocities[2])) {
    throw UsageError("--velocities: expected MIN,MAX,STEPS with 0 < MIN <= MAX and an integer STEPS >= 1");
  }
  for (const std::string& d : args.descriptors) {
    const auto names = GlobalDescriptorNames();
    if (std::find(names.begin(), names.end(), d) == names.end()) {
      throw UsageError("--descriptors: unknown descriptor '" + d + "'");
    }
  }
  const PlaceDataset data = args.layout == "vprbench"
                                ? LoadVprBenchLayout(args.dataset)
                                : LoadSameNameLayout(args.dataset, args.query, args.ref, args.tolerance);
  if (data.queries.empty() || data.references.empty()) throw IoError(args.dataset, "no query or reference images");
  if (!args.plot.empty()) EnsureDirectory(args.plot);
  cv::setNumThreads(1);
  StdoutToStderr to_stderr(args.json == "-");
  MarkdownTable table({"descriptor", "dims", "R@1", "R@5", "R@10", "R@20", "AUC-PR (VPR-Bench)", "EP",
                       "R@100P (VPR-Bench)", "AUC single (tut.)", "R@100P single (tut.)", "AUC multi (tut.)",
                       "encode ms", "match us/pair"});
  const std::vector<int> sizes = {1, 10, 100, 1000, 10000};
  std::vector<std::string> scale_header = {"descriptor"};
  for (int n : sizes) scale_header.push_back(std::to_string(n) + " refs (ms)");
  MarkdownTable scaling(scale_header);
  PlotSpec pr, rn;
  pr.title = "Precision-recall (VPR-Bench, top-1), " + fs::path(args.dataset).filename().string();
  pr.x_label = "recall";
  pr.y_label = "precision";
  pr.x_min = 0, pr.x_max = 1, pr.y_min = 0, pr.y_max = 1;
  rn.title = "Recall@N, " + fs::path(args.dataset).filename().string();
  rn.x_label = "N";
  rn.y_label = "recall@N";
  rn.y_min = 0, rn.y_max = 1;
  nlohmann::json results = nlohmann::json::array();
  auto add_row = [&](const std::string& name, int dims, const SimilarityMatrix& S, const PlaceGroundTruth& gt,
                     double encode_ms, double match_us) {
    const PlaceMetrics m = ComputePlaceMetrics(S, gt);
    table.AddRow({name, std::to_string(dims), FormatDouble(m.recall_at_1, 4), FormatDouble(m.recall_at_5, 4),
                  FormatDouble(m.recall_at_10, 4), FormatDouble(m.recall_at_20, 4), FormatDouble(m.auc_pr_vprbench, 4),
                  FormatDouble(m.extended_precision, 4), FormatDouble(m.r_at_100p_vprbench, 4),
                  FormatDouble(m.auc_pr_tutorial_single, 4), FormatDouble(m.r_at_100p_tutorial_single, 4),
                  FormatDouble(m.auc_pr_tutorial_multi, 4), FormatDouble(encode_ms, 2), FormatDouble(match_us, 3)});
    nlohmann::json j = MetricsJson(m);
    j["descriptor"] = name;
    j["encoding_ms"] = encode_ms;
    j["matching_us_per_pair"] = match_us;
    results.push_back(j);
    const PrCurve c = VprBenchPrCurve(S, gt);
    pr.series.push_back({name, c.recall, c.precision});
    PlotSeries r{name, {}, {}};
    for (int n = 1; n <= 20; ++n) {
      r.x.push_back(n);
      r.y.push_back(RecallAtN(S, gt, n));
    }
    rn.series.push_back(r);
  };
  for (const std::string& name : args.descriptors) {
    const auto desc = CreateGlobalDescriptor(name);
    cv::Mat refs(static_cast<int>(data.references.size()), desc->Dimensions(), CV_32F);
    cv::Mat queries(static_cast<int>(data.queries.size()), desc->Dimensions(), CV_32F);
    cv::Mat d;
    for (size_t i = 0; i < data.references.size(); ++i) {
      desc->Compute(ReadImage(data.references[i], cv::IMREAD_COLOR), &d);
      d.copyTo(refs.row(static_cast<int>(i)));
    }
    std::vector<double> encode;
    for (size_t i = 0; i < data.queries.size(); ++i) {
      const cv::Mat img = ReadImage(data.queries[i], cv::IMREAD_COLOR);
      Timer t;
      desc->Compute(img, &d);
      encode.push_back(t.ElapsedMs());
      d.copyTo(queries.row(static_cast<int>(i)));
    }
    Timer t;
    const SimilarityMatrix S = ComputeSimilarity(queries, refs, desc->Similarity());
    const double match_us = t.ElapsedMs() * 1000.0 / (static_cast<double>(S.queries) * S.references);
    const double encode_ms = Summarize(encode).median;
    add_row(name, desc->Dimensions(), S, data.ground_truth, encode_ms, match_us);
    if (args.sequence > 0) {
      SequenceMatchingOptions o;
      o.length = args.sequence;
      o.min_velocity = args.velocities[0];
      o.max_velocity = args.velocities[1];
      o.velocity_steps = static_cast<int>(args.velocities[2]);
      Timer ts;
      const SimilarityMatrix seq = SequenceMatch(S, o);
      const double seq_us = match_us + ts.ElapsedMs() * 1000.0 / (static_cast<double>(S.queries) * S.references);
      add_row(name + "+seq" + std::to_string(args.sequence), desc->Dimensions(), seq, data.ground_truth, encode_ms,
              seq_us);
    }
    std::vector<std::string> row = {name};
    for (int n : sizes) {
      const double bytes = static_cast<double>(n) * desc->Dimensions() * 4;
      row.push_back(bytes > 512e6 ? "(over 512 MB)" : FormatDouble(QueryTimeMs(queries.row(0), refs, n, desc->Similarity()), 3));
    }
    scaling.AddRow(row);
    std::cerr << "  " << name << ": done\n";
  }
  std::string command = "lowvis place eval --dataset " + args.dataset + " --layout " + args.layout;
  if (args.layout == "samename") {
    command += " --query " + args.query + " --ref " + args.ref + " --tolerance " + std::to_string(args.tolerance);
  }
  if (args.sequence > 0) {
    command += " --sequence " + std::to_string(args.sequence) + " --velocities " + FormatDouble(args.velocities[0], 2) +
               "," + FormatDouble(args.velocities[1], 2) + "," + std::to_string(static_cast<int>(args.velocities[2]));
  }
  std::cout << "### " << args.dataset << " (" << data.queries.size() << " queries, " << data.references.size()
            << " references)\n\n"
            << table.ToString()
            << "\nencode ms: median per query image (read excluded), 1 thread; match us/pair: similarity matrix "
               "time / (queries x references) (VPR-Bench's matching time per descriptor pair); +seqL adds "
               "sequence matching (L frames, --velocities).\n\n### Query time against N references\n\n"
            << scaling.ToString() << "\nReproduce: " << command << "\n";
  if (!args.plot.empty()) {
    const std::string stem = fs::path(args.dataset).filename().string();
    const std::string f1 = (fs::path(args.plot) / ("pr_" + stem + ".png")).string();
    const std::string f2 = (fs::path(args.plot) / ("recall_at_n_" + stem + ".png")).string();
    WriteImageOutput(f1, RenderLinePlot(pr), args.force);
    WriteImageOutput(f2, RenderLinePlot(rn), args.force);
    std::cout << "Plots: " << f1 << ", " << f2 << "\n";
  }
  to_stderr.Restore();
  if (!args.json.empty()) WriteJsonOutput(args.json, {{"command", command}, {"results", results}}, args.force);
  return kExitOk;
}

}  // namespace

void AddPlaceCommand(CLI::App& app, Action* action) {
  CLI::App* place = app.add_subcommand("place", "Visual place recognition");
  place->require_subcommand(1);
  auto eval_args = std::make_shared<PlaceEvalArgs>();
  CLI::App* eval = place->add_subcommand(
      "eval", "R@N, AUC-PR (both conventions), R@100P, encoding and matching time of global descriptors");
  eval->add_option("--dataset", eval_args->dataset, "Dataset directory")->required();
  eval->add_option("--layout", eval_args->layout, "vprbench (query/, ref/, ground_truth_new.csv) or samename")
      ->check(CLI::IsMember({"vprbench", "samename"}))
      ->capture_default_str();
  eval->add_option("--query", eval_args->query, "Query sub-directory (samename layout)")->capture_default_str();
  eval->add_option("--ref", eval_args->ref, "Reference sub-directory (samename layout)")->capture_default_str();
  eval->add_option("--descriptors", eval_args->descriptors, "Global descriptors")
      ->delimiter(',')
      ->capture_default_str();
  eval->add_option("--sequence", eval_args->sequence, "Also score sequence matching with L frames (0 = off)")
      ->capture_default_str();
  eval->add_option("--velocities", eval_args->velocities,
                   "Sequence matching velocities MIN,MAX,STEPS (reference frames per query frame)")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  eval->add_option("--tolerance", eval_args->tolerance, "Frames of tolerance (samename layout)")->capture_default_str();
  eval->add_option("--json", eval_args->json, "Write {command, results: [...]} to FILE or '-'");
  eval->add_option("--plot", eval_args->plot, "Write PR and Recall@N curves as PNG into DIR");
  AddForceFlag(eval, &eval_args->force);
  eval->callback([eval_args, action] { *action = [eval_args] { return RunPlaceEval(*eval_args); }; });
  auto args = std::make_shared<PlaceMetricsArgs>();
  CLI::App* metrics = place->add_subcommand(
      "metrics", "Every VPR metric (VPR-Bench and VPR_Tutorial conventions) of a similarity matrix");
  metrics->add_option("--scores", args->scores,
                      "CSV, one row per query, one column per reference, higher = more similar; # comments")
      ->required();
  metrics->add_option("--gt", args->gt, "CSV lines 'query_index,ref ref ...' (# comments)")->required();
  metrics->add_option("--json", args->json, "Write the metrics as JSON to FILE or '-'");
  AddForceFlag(metrics, &args->force);
  metrics->callback([args, action] { *action = [args] { return RunPlaceMetrics(*args); }; });
}

}  // namespace lowvis::cli
