// lowvis vp: full lines (FSG), vanishing points and the horizon of images;
// lowvis eval vp: their accuracy and speed on YorkUrban.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/baselines/line_baselines.h"
#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/data.h"
#include "lowvis/eval/plot.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/vp_metrics.h"
#include "lowvis/eval/yorkurban.h"
#include "lowvis/vp/fsg.h"
#include "lowvis/vp/vanishing_points.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

// The three stages on one image, with their times.
struct StageOutput {
  Segments segments;
  FsgResult grouped;
  Segments lines;          // what the VP stage saw: FSG lines (noise dropped) or the segments
  std::vector<int> line_index;  // lines[i] is FSG line line_index[i] (grouping only)
  VpResult vp;
  std::vector<int> segment_labels;
  std::vector<int> line_labels;
  double segments_ms = 0, group_ms = 0, vp_ms = 0;
};

// FSG lines without the noise singletons.
void KeepMeaningfulLines(const FsgResult& grouped, Segments* lines, std::vector<int>* index) {
  lines->clear();
  index->clear();
  for (int i = 0; i < grouped.size(); ++i) {
    if (grouped.noise[i]) continue;
    lines->push_back(grouped.lines[i]);
    index->push_back(i);
  }
}

// How the VP stage uses FSG: not at all, FSG's full lines as the MSAC
// hypotheses with the segments scored and refined (the default), or FSG's
// lines alone.
enum class Grouping { kNone, kFsg, kFsgLinesOnly };

void GroupAndEstimate(FsgGrouper* grouper, VpEstimator* estimator, cv::Size size,
                      Grouping grouping, const PinholeCamera* camera, StageOutput* out) {
  Timer timer;
  const bool group = grouping != Grouping::kNone;
  if (group) {
    grouper->Group(out->segments, size, &out->grouped);
    KeepMeaningfulLines(out->grouped, &out->lines, &out->line_index);
  } else {
    out->grouped = FsgResult();
    out->lines = out->segments;
    out->line_index.clear();
  }
  out->group_ms = group ? timer.ElapsedMs() : 0.0;
  timer.Reset();
  const Segments& scored = grouping == Grouping::kFsgLinesOnly ? out->lines : out->segments;
  const Segments* hypotheses = grouping == Grouping::kFsg ? &out->lines : nullptr;
  if (camera != nullptr) {
    estimator->EstimateCalibrated(scored, size, *camera, &out->vp, hypotheses);
  } else {
    estimator->EstimateUncalibrated(scored, size, &out->vp, hypotheses);
  }
  out->vp_ms = timer.ElapsedMs();
  if (&scored == &out->segments) {
    out->segment_labels = out->vp.labels;
    LabelSegments(out->lines, out->vp.vps, estimator->options().label_threshold_deg,
                  &out->line_labels);
  } else {
    out->line_labels = out->vp.labels;
    LabelSegments(out->segments, out->vp.vps, estimator->options().label_threshold_deg,
                  &out->segment_labels);
  }
}

const cv::Scalar kVpColours[] = {{40, 40, 255}, {40, 220, 40}, {255, 120, 30}, {0, 200, 255},
                                 {255, 0, 255}, {255, 255, 0}};

cv::Mat DrawVp(const cv::Mat& image, const StageOutput& out) {
  cv::Mat canvas;
  if (image.channels() == 1) cv::cvtColor(image, canvas, cv::COLOR_GRAY2BGR);
  else if (image.channels() == 4) cv::cvtColor(image, canvas, cv::COLOR_BGRA2BGR);
  else canvas = image.clone();
  canvas = canvas * 0.5;
  constexpr int kShift = 4;
  auto fixed = [](double x, double y) {
    return cv::Point(cvRound(x * (1 << kShift)), cvRound(y * (1 << kShift)));
  };
  for (size_t i = 0; i < out.segments.size(); ++i) {
    const Segment& s = out.segments[i];
    const int label = out.segment_labels[i];
    const cv::Scalar colour = label >= 0 ? kVpColours[label % 6] : cv::Scalar(160, 160, 160);
    cv::line(canvas, fixed(s.x0, s.y0), fixed(s.x1, s.y1), colour, label >= 0 ? 2 : 1, cv::LINE_AA,
             kShift);
  }
  for (size_t j = 0; j < out.vp.vps.size(); ++j) {
    const cv::Vec3d& p = out.vp.vps[j].point;
    if (std::abs(p[2]) < 1e-12) continue;
    const double x = p[0] / p[2], y = p[1] / p[2];
    if (x < -2 * canvas.cols || x > 3 * canvas.cols || y < -2 * canvas.rows || y > 3 * canvas.rows) continue;
    cv::circle(canvas, fixed(x, y), 6 << kShift, kVpColours[j % 6], 2, cv::LINE_AA, kShift);
  }
  if (out.vp.has_horizon) {
    const cv::Vec3d& h = out.vp.horizon;
    // Horizon as the segment of the line inside the image.
    std::vector<cv::Point2d> pts;
    const double W = canvas.cols - 1, H = canvas.rows - 1;
    if (std::abs(h[1]) > 1e-12) {
      for (double x : {0.0, W}) {
        const double y = -(h[0] * x + h[2]) / h[1];
        if (y >= 0 && y <= H) pts.emplace_back(x, y);
      }
    }
    if (std::abs(h[0]) > 1e-12) {
      for (double y : {0.0, H}) {
        const double x = -(h[1] * y + h[2]) / h[0];
        if (x >= 0 && x <= W) pts.emplace_back(x, y);
      }
    }
    if (pts.size() >= 2) {
      cv::line(canvas, fixed(pts[0].x, pts[0].y), fixed(pts[1].x, pts[1].y), cv::Scalar(0, 255, 255),
               2, cv::LINE_AA, kShift);
    }
  }
  return canvas;
}

nlohmann::json VpJson(const StageOutput& out) {
  nlohmann::json j;
  j["status"] = ToString(out.vp.status);
  j["calibrated"] = out.vp.calibrated;
  // Uncalibrated: the self-calibrated focal length (px), null when not estimated.
  if (!out.vp.calibrated) {
    j["focal_estimate"] =
        out.vp.focal_estimate > 0 ? nlohmann::json(out.vp.focal_estimate) : nlohmann::json(nullptr);
  }
  nlohmann::json vps = nlohmann::json::array();
  for (const VanishingPoint& vp : out.vp.vps) {
    nlohmann::json v = {{"x", vp.point[0]}, {"y", vp.point[1]}, {"w", vp.point[2]},
                        {"support", vp.support}, {"lines", vp.lines}};
    if (out.vp.calibrated) {
      v["direction"] = {vp.direction[0], vp.direction[1], vp.direction[2]};
    } else {
      v["direction"] = nullptr;
    }
    vps.push_back(std::move(v));
  }
  j["vps"] = std::move(vps);
  if (out.vp.has_horizon) {
    j["horizon"] = {out.vp.horizon[0], out.vp.horizon[1], out.vp.horizon[2]};
  } else {
    j["horizon"] = nullptr;
  }
  j["zenith"] = out.vp.zenith >= 0 ? nlohmann::json(out.vp.zenith) : nlohmann::json(nullptr);
  nlohmann::json segs = nlohmann::json::array();
  for (const Segment& s : out.segments) segs.push_back({s.x0, s.y0, s.x1, s.y1});
  j["segments"] = std::move(segs);
  nlohmann::json lines = nlohmann::json::array();
  for (size_t i = 0; i < out.lines.size(); ++i) {
    const Segment& l = out.lines[i];
    nlohmann::json members = nlohmann::json::array();
    if (!out.line_index.empty()) {
      const int g = out.line_index[i];
      for (int k = 0; k < out.grouped.MemberCount(g); ++k) members.push_back(out.grouped.Members(g)[k]);
    } else {
      members.push_back(i);
    }
    lines.push_back({{"endpoints", {l.x0, l.y0, l.x1, l.y1}},
                     {"segments", std::move(members)},
                     {"label", out.line_labels.empty() ? -1 : out.line_labels[i]}});
  }
  j["lines"] = std::move(lines);
  j["labels"] = out.segment_labels;
  j["ms"] = {{"segments", out.segments_ms}, {"group", out.group_ms}, {"vp", out.vp_ms}};
  return j;
}

// ---------------------------------------------------------------------------
// lowvis vp

struct VpArgs {
  std::vector<std::string> images;
  double focal = 0;
  std::vector<double> pp;
  std::string segments = "elsed";
  bool no_group = false;
  std::string json;
  std::string draw;
  uint64_t seed = 1;
  bool force = false;
};

int RunVp(const VpArgs& args) {
  if (!args.pp.empty() && !(args.focal > 0)) {
    throw UsageError("--pp: needs --focal (the principal point alone is no calibration)");
  }
  if (!args.pp.empty() && args.pp.size() != 2) {
    throw UsageError("--pp: expected CX,CY, got " + std::to_string(args.pp.size()) + " values");
  }
  cv::setNumThreads(1);
  auto detector = CreateLineDetector(args.segments);
  FsgGrouper grouper;
  VpOptions options;
  options.seed = args.seed;
  VpEstimator estimator(options);
  StdoutToStderr to_stderr(args.json == "-");
  std::ostream& log = std::cout;
  if (!args.draw.empty()) EnsureDirectory(args.draw);
  nlohmann::json out;
  out["segments"] = args.segments;
  out["grouping"] = !args.no_group;
  out["images"] = nlohmann::json::array();
  StageOutput stage;
  for (const std::string& path : args.images) {
    const cv::Mat image = ReadImage(path, cv::IMREAD_COLOR);
    const cv::Mat gray = ToGray8(image, path);
    Timer timer;
    detector->Detect(gray, &stage.segments);
    stage.segments_ms = timer.ElapsedMs();
    PinholeCamera camera;
    const bool calibrated = args.focal > 0;
    if (calibrated) {
      camera.fx = camera.fy = args.focal;
      camera.cx = args.pp.empty() ? 0.5 * (gray.cols - 1) : args.pp[0];
      camera.cy = args.pp.empty() ? 0.5 * (gray.rows - 1) : args.pp[1];
    }
    GroupAndEstimate(&grouper, &estimator, gray.size(),
                     args.no_group ? Grouping::kNone : Grouping::kFsg, calibrated ? &camera : nullptr,
                     &stage);
    nlohmann::json entry = {{"path", path}, {"width", gray.cols}, {"height", gray.rows}};
    entry.update(VpJson(stage));
    out["images"].push_back(std::move(entry));
    log << path << ": " << ToString(stage.vp.status) << ", " << stage.vp.vps.size() << " VPs, "
        << stage.segments.size() << " segments -> " << stage.lines.size() << " lines; "
        << FormatDouble(stage.segments_ms, 2) << " + " << FormatDouble(stage.group_ms, 2) << " + "
        << FormatDouble(stage.vp_ms, 2) << " ms (" << args.segments << ", group, vp)\n";
    if (!args.draw.empty()) {
      const std::string file = (fs::path(args.draw) / (Stem(path) + "_vp.png")).string();
      WriteImageOutput(file, DrawVp(image, stage), args.force);
      log << "  drawn: " << file << "\n";
    }
  }
  to_stderr.Restore();
  if (!args.json.empty()) WriteJsonOutput(args.json, out, args.force);
  return kExitOk;
}

// ---------------------------------------------------------------------------
// lowvis eval vp

struct EvalVpArgs {
  std::string data;
  std::string json;
  std::string plot;
  uint64_t seed = 1;
  bool force = false;
};

struct Variant {
  std::string detector;
  Grouping grouping;
  bool calibrated;
  std::string Name() const {
    std::string n = detector == "elsed" ? "ELSED" : "LSD";
    n += grouping == Grouping::kFsg ? "+FSG" : grouping == Grouping::kFsgLinesOnly ? "+FSG lines only" : "";
    n += calibrated ? ", calibrated" : ", uncalibrated";
    return n;
  }
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  return Summarize(std::move(v)).median;
}

int RunEvalVp(const EvalVpArgs& args) {
  cv::setNumThreads(1);
  StdoutToStderr to_stderr(args.json == "-");
  const std::string york = RequireDataset("yorkurban", args.data);
  const YorkUrbanDataset dataset = LoadYorkUrban(york);
  const PinholeCamera camera{dataset.camera.fx, dataset.camera.fy, dataset.camera.cx,
                             dataset.camera.cy};
  std::vector<cv::Mat> images;
  for (const auto& im : dataset.images) {
    images.push_back(ToGray8(ReadImage(im.image_path, cv::IMREAD_GRAYSCALE), im.image_path));
  }
  if (!args.plot.empty()) {
    EnsureDirectory(args.plot);
    const std::string file = (fs::path(args.plot) / "vp_horizon_cdf.png").string();
    std::error_code ec;
    if (!args.force && fs::exists(file, ec)) {
      throw IoError(file, "exists; refusing to overwrite it (pass --force to replace it)");
    }
  }
  // Segments once per detector (timed once per image).
  std::vector<std::string> detectors = {"elsed", "lsd"};
  std::vector<std::vector<Segments>> segments(detectors.size());
  std::vector<std::vector<double>> detect_ms(detectors.size());
  for (size_t d = 0; d < detectors.size(); ++d) {
    auto det = CreateLineDetector(detectors[d]);
    det->Detect(images[0]);  // warm-up
    for (const cv::Mat& img : images) {
      Timer t;
      segments[d].push_back(det->Detect(img));
      detect_ms[d].push_back(t.ElapsedMs());
    }
  }
  std::vector<Variant> variants;
  for (bool calibrated : {true, false}) {
    for (const std::string& det : detectors) {
      for (Grouping g : {Grouping::kFsg, Grouping::kNone, Grouping::kFsgLinesOnly}) {
        variants.push_back({det, g, calibrated});
      }
    }
  }
  MarkdownTable table({"variant", "horizon AUC", "horizon err median", "VP err median (deg)",
                       "VP err mean (deg)", "failures", "segments ms", "group ms", "vp ms",
                       "lines/image"});
  PlotSpec plot;
  plot.title = "Horizon error on YorkUrban (" + std::to_string(images.size()) + " images)";
  plot.x_label = "horizon error (fraction of the image height)";
  plot.y_label = "fraction of images";
  plot.x_min = 0;
  plot.x_max = 0.25;
  plot.y_min = 0;
  plot.y_max = 1;
  plot.width = 900;
  plot.height = 640;
  nlohmann::json results = nlohmann::json::array();
  VpOptions options;
  options.seed = args.seed;
  for (const Variant& v : variants) {
    const size_t d = v.detector == "elsed" ? 0 : 1;
    FsgGrouper grouper;
    VpEstimator estimator(options);
    std::vector<double> horizon_errors, vp_errors, group_ms, vp_ms;
    double lines = 0;
    int failures = 0;
    nlohmann::json per_image = nlohmann::json::array();
    StageOutput stage;
    for (size_t i = 0; i < images.size(); ++i) {
      const YorkUrbanImage& im = dataset.images[i];
      stage.segments = segments[d][i];
      GroupAndEstimate(&grouper, &estimator, images[i].size(), v.grouping,
                       v.calibrated ? &camera : nullptr, &stage);
      group_ms.push_back(stage.group_ms);
      vp_ms.push_back(stage.vp_ms);
      lines += static_cast<double>(stage.lines.size());
      const cv::Vec3d truth = GroundTruthHorizon(im, dataset.camera);
      const double herr = stage.vp.has_horizon
                              ? HorizonError(stage.vp.horizon, truth, images[i].size())
                              : std::numeric_limits<double>::infinity();
      if (!stage.vp.has_horizon) ++failures;
      horizon_errors.push_back(herr);
      nlohmann::json entry = {{"name", im.name},
                              {"status", ToString(stage.vp.status)},
                              {"horizon_error", std::isfinite(herr) ? nlohmann::json(herr)
                                                                     : nlohmann::json(nullptr)}};
      if (v.calibrated) {
        // Our camera frame has y down; YorkUrban's has y up.
        std::vector<cv::Vec3d> est;
        for (const VanishingPoint& vp : stage.vp.vps) {
          est.emplace_back(vp.direction[0], -vp.direction[1], vp.direction[2]);
        }
        const std::vector<cv::Vec3d> gt(im.vp_directions.begin(), im.vp_directions.end());
        const std::vector<double> errs = AssignedDirectionErrorsDeg(gt, est);
        vp_errors.insert(vp_errors.end(), errs.begin(), errs.end());
        entry["vp_errors_deg"] = errs;
      }
      per_image.push_back(std::move(entry));
    }
    const double auc = ErrorAucPercent(horizon_errors, 0.25);
    const double n = static_cast<double>(images.size());
    double vp_mean = 0;
    for (double e : vp_errors) vp_mean += e / static_cast<double>(vp_errors.size());
    table.AddRow({v.Name(), FormatDouble(auc, 2) + "%", FormatDouble(Median(horizon_errors), 4),
                  v.calibrated ? FormatDouble(Median(vp_errors), 2) : "-",
                  v.calibrated ? FormatDouble(vp_mean, 2) : "-", std::to_string(failures),
                  FormatDouble(Median(detect_ms[d]), 2),
                  v.grouping != Grouping::kNone ? FormatDouble(Median(group_ms), 3) : "-",
                  FormatDouble(Median(vp_ms), 3),
                  FormatDouble(lines / n, 1)});
    if (v.grouping != Grouping::kFsgLinesOnly) {  // 8 curves: the colour cycle has 10
      PlotSeries series;
      series.name = v.Name() + " (AUC " + FormatDouble(auc, 1) + "%)";
      ErrorCdf(horizon_errors, 0.25, &series.x, &series.y);
      plot.series.push_back(std::move(series));
    }
    nlohmann::json r = {{"variant", v.Name()},
                        {"segments", v.detector},
                        {"grouping", v.grouping == Grouping::kNone ? "none"
                                     : v.grouping == Grouping::kFsg ? "fsg" : "fsg_lines_only"},
                        {"calibrated", v.calibrated},
                        {"horizon_auc_percent", auc},
                        {"horizon_error_median", Median(horizon_errors)},
                        {"failures", failures},
                        {"ms", {{"segments", Median(detect_ms[d])},
                                {"group", v.grouping != Grouping::kNone ? Median(group_ms) : 0.0},
                                {"vp", Median(vp_ms)}}},
                        {"lines_per_image", lines / n},
                        {"images", std::move(per_image)}};
    if (v.calibrated) {
      r["vp_error_median_deg"] = Median(vp_errors);
      r["vp_error_mean_deg"] = vp_mean;
    }
    results.push_back(std::move(r));
    std::cerr << "eval vp: " << v.Name() << " done\n";
  }
  std::string command = "lowvis eval vp";
  if (!args.data.empty()) command += " --data " + args.data;
  if (args.seed != 1) command += " --seed " + std::to_string(args.seed);
  if (!args.plot.empty()) command += " --plot " + args.plot;
  std::cout << "### Vanishing points and horizon on YorkUrban (" << images.size()
            << " images, " << york << ")\n\n"
            << table.ToString()
            << "\nHorizon AUC over errors in [0, 0.25] of the image height (METHODS §4.6); VP "
               "error: angle to the 3 ground-truth directions under the optimal assignment. "
               "Times: median per image, one thread.\n";
  if (!args.plot.empty()) {
    const std::string file = (fs::path(args.plot) / "vp_horizon_cdf.png").string();
    WriteImageOutput(file, RenderLinePlot(plot), true);  // existence checked up front
    std::cout << "CDF plot: " << file << "\n";
  }
  std::cout << "Reproduce: " << command << "\n";
  to_stderr.Restore();
  if (!args.json.empty()) {
    WriteJsonOutput(args.json,
                    {{"command", command}, {"images", images.size()}, {"results", results}},
                    args.force);
  }
  return kExitOk;
}

}  // namespace

// Used by `lowvis demo` (declared in commands.h): ELSED + FSG + uncalibrated
// VPs of a BGR image, drawn as by `lowvis vp --draw`; *row receives the
// segment count, FSG line count, VP count, zenith, horizon slope (deg) and the
// group / VP times in ms.
cv::Mat DemoVanishingPoints(const cv::Mat& image, std::vector<std::string>* row) {
  const cv::Mat gray = ToGray8(image, "image");
  auto elsed = CreateLineDetector("elsed");
  FsgGrouper grouper;
  VpEstimator estimator;
  StageOutput stage;
  elsed->Detect(gray, &stage.segments);
  GroupAndEstimate(&grouper, &estimator, gray.size(), Grouping::kFsg, nullptr, &stage);
  row->clear();
  row->push_back(std::to_string(stage.segments.size()));
  row->push_back(std::to_string(stage.lines.size()));
  row->push_back(std::to_string(stage.vp.vps.size()));
  row->push_back(stage.vp.zenith >= 0 ? std::to_string(stage.vp.zenith) : "-");
  row->push_back(stage.vp.has_horizon
                     ? FormatDouble(std::atan2(-stage.vp.horizon[0], stage.vp.horizon[1]) * 180 / CV_PI, 1)
                     : "-");
  row->push_back(FormatDouble(stage.group_ms, 2));
  row->push_back(FormatDouble(stage.vp_ms, 2));
  return DrawVp(image, stage);
}

void AddVpCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<VpArgs>();
  CLI::App* cmd = app.add_subcommand(
      "vp", "Full lines (FSG), vanishing points and the horizon of images");
  cmd->add_option("IMAGE", args->images, "Input images (any format OpenCV reads)")->required();
  cmd->add_option("--focal", args->focal,
                  "Focal length in pixels: calibrated Manhattan frame (3 orthogonal VPs); "
                  "without it, uncalibrated (2 or more VPs)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--pp", args->pp, "Principal point CX,CY in pixels (default: the image centre)")
      ->delimiter(',')
      ->expected(2);
  cmd->add_option("--segments", args->segments, "Segment detector")
      ->check(CLI::IsMember({"elsed", "lsd"}))
      ->capture_default_str();
  cmd->add_flag("--no-group", args->no_group, "Skip FSG grouping: estimate from the segments");
  cmd->add_option("--json", args->json,
                  "Write {segments, grouping, images: [{path, width, height, status, calibrated, "
                  "focal_estimate (uncalibrated), vps: [{x, y, w, direction, support, lines}], "
                  "horizon: [a, b, c], zenith, "
                  "segments, lines: [{endpoints, segments, label}], labels, ms: {segments, group, "
                  "vp}}]} to FILE or '-' (pixels, pixel centres at integer coordinates)");
  cmd->add_option("--draw", args->draw,
                  "Write each image with its segments coloured by VP and the horizon into DIR");
  cmd->add_option("--seed", args->seed, "MSAC sampling seed")->capture_default_str();
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunVp(*args); }; });
}

void AddEvalVpCommand(CLI::App& eval, Action* action) {
  auto args = std::make_shared<EvalVpArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "vp", "YorkUrban VP angular error, horizon error CDF/AUC and time per stage of the variants");
  cmd->add_option("--data", args->data, "Dataset root (default: $LOWVIS_DATA or ../shared/data)");
  cmd->add_option("--json", args->json, "Write {command, images, results: [...]} to FILE or '-'");
  cmd->add_option("--plot", args->plot, "Write the horizon-error CDF as DIR/vp_horizon_cdf.png");
  cmd->add_option("--seed", args->seed, "MSAC sampling seed")->capture_default_str();
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunEvalVp(*args); }; });
}

}  // namespace lowvis::cli
