// lowvis slam run / compare (eval: cmd_slam_eval.cc): the RGB-D graph SLAM
// of Hartmann et al. (ECMR 2013) on TUM-layout sequences.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/plot.h"
#include "lowvis/eval/report.h"
#include "lowvis/eval/rgbd_synthetic.h"
#include "lowvis/eval/slam_runs.h"
#include "lowvis/eval/trajectory_plot.h"
#include "lowvis/eval/tum.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/slam/slam_options.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct SlamRunArgs {
  std::string sequence;
  std::string descriptor = "orb";
  std::string detector;
  int max_features = 1000;
  std::string camera;
  double speed = 0;
  std::string out, keyframes_out, odometry_out, json, plot;
  std::vector<std::string> set;
  bool quiet = false;
  bool force = false;
};

// "[#####     ] 120/200 frames  31.2 fps" on stderr, redrawn in place.
void DrawProgress(int done, int total, int processed, const Timer& timer) {
  static int last = -1;
  const int percent = total > 0 ? 100 * done / total : 100;
  if (percent == last && done < total) return;
  last = percent;
  const double s = timer.ElapsedMs() / 1000.0;
  const int filled = total > 0 ? 30 * done / total : 30;
  std::fprintf(stderr,
               "\rslam [%-30s] %d/%d frames, %d processed, %5.1f fps",
               std::string(static_cast<size_t>(filled), '#').c_str(),
               done,
               total,
               processed,
               s > 0 ? processed / s : 0.0);
  if (done >= total) std::fprintf(stderr, "\n");
}

nlohmann::json SummaryJson(const slam::SlamSummary& s) {
  return {{"frames", s.frames},
          {"processed", s.processed},
          {"dropped", s.dropped},
          {"front_end_ms",
           {{"median", s.front_end_ms_median}, {"mean", s.front_end_ms_mean}, {"p95", s.front_end_ms_p95}}},
          {"extract_ms_median", s.extract_ms_median},
          {"back_end_ms", {{"median", s.back_end_ms_median}, {"max", s.back_end_ms_max}}},
          {"optimise_ms", {{"median", s.optimise_ms_median}, {"max", s.optimise_ms_max}}},
          {"nodes", s.nodes},
          {"links", s.links},
          {"loop_closures", s.loop_closures},
          {"links_removed", s.links_removed},
          {"tracking_losses", s.tracking_losses},
          {"lost_frames", s.lost_frames},
          {"restarts", s.restarts},
          {"detector", s.detector},
          {"descriptor", s.descriptor},
          {"extract_us_per_keypoint", s.extract_us_per_keypoint},
          {"vo_inlier_share", s.vo_inlier_share},
          {"repository_ms", s.repository_ms},
          {"links_per_node", s.links_per_node}};
}

nlohmann::json AccuracyJson(const SlamAccuracy& a) {
  return {{"pairs", a.ate.pairs},
          {"ate", {{"rmse", a.ate.rmse}, {"mean", a.ate.mean}, {"median", a.ate.median}}},
          {"rpe",
           {{"delta_s", 1.0},
            {"pairs", a.rpe.pairs},
            {"trans_rmse", a.rpe.trans_rmse},
            {"rot_rmse_deg", a.rpe.rot_rmse_deg}}}};
}

// --set KEY=VALUE ...: a bad key or value is a usage error.
void ApplySetOptions(const std::vector<std::string>& set, slam::SlamOptions* options) {
  for (const std::string& a : set) {
    try {
      slam::SetSlamOption(options, a);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--set: ") + e.what());
    }
  }
  try {
    options->Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--set: ") + e.what());
  }
}

void RefuseExisting(const std::string& path, bool force) {
  if (!path.empty() && path != "-" && !force && fs::exists(path)) {
    throw IoError(path, "exists (pass --force to replace it)");
  }
}

int RunSlamRun(const SlamRunArgs& args) {
  // Refuse before the run: nothing is written unless everything can be.
  RefuseExisting(args.out, args.force);
  RefuseExisting(args.keyframes_out, args.force);
  RefuseExisting(args.odometry_out, args.force);
  RefuseExisting(args.json, args.force);
  if (!args.plot.empty() && !args.force) {
    RefuseExisting(args.plot + "/trajectory.png", false);
    RefuseExisting(args.plot + "/errors.png", false);
  }
  const RgbdSequence sequence = OpenTumSequence(args.sequence, args.camera);
  if (sequence.frames.empty()) throw IoError(args.sequence, "no associated rgb/depth frames");
  slam::SlamOptions options;
  options.descriptor = args.descriptor;
  options.detector = args.detector;
  options.max_features = args.max_features;
  ApplySetOptions(args.set, &options);
  SlamRunOptions ro;
  ro.speed = args.speed;
  const Timer timer;
  if (!args.quiet) {
    ro.progress = [&timer](int done, int total, int processed) {
      DrawProgress(done, total, processed, timer);
    };
  }
  const SlamRun run = RunSlam(sequence, options, ro);
  const slam::SlamSummary& s = run.result.summary;
  nlohmann::json json = SummaryJson(s);
  json["sequence"] = args.sequence;
  json["speed"] = args.speed;
  json["wall_s"] = run.wall_s;
  json["options"] = DescribeSlamOptions(options);
  json["per_frame"] = nlohmann::json::array();
  for (const slam::SlamFrame& f : run.result.frames) {
    json["per_frame"].push_back({{"timestamp", f.timestamp},
                                 {"processed", f.processed},
                                 {"status", slam::TrackingStatusName(f.state.status)},
                                 {"reason", f.state.reason},
                                 {"matches", f.state.matches},
                                 {"inliers", f.state.inliers},
                                 {"keypoints", f.keypoints},
                                 {"node", f.node},
                                 {"front_end_ms", f.front_end_ms}});
  }
  std::ostringstream report;
  report << "frames " << s.frames << ", processed " << s.processed << ", dropped " << s.dropped << ", nodes "
         << s.nodes << ", links " << s.links << ", loop closures " << s.loop_closures << ", links removed "
         << s.links_removed << ", tracking losses " << s.tracking_losses << "\nfront end "
         << s.front_end_ms_median << " ms median (" << s.front_end_ms_p95 << " p95), back end "
         << s.back_end_ms_median << " ms median (" << s.back_end_ms_max << " max)\n";
  for (const slam::SlamFrame& f : run.result.frames) {
    if (f.processed && f.state.status == slam::TrackingStatus::kLost) {
      report << "  lost at " << std::fixed << f.timestamp << ": " << f.state.reason << "\n";
      report.unsetf(std::ios::fixed);
    }
  }
  if (!sequence.groundtruth.empty() && !run.result.trajectory.empty()) {
    const SlamAccuracy acc = EvaluateSlamTrajectory(sequence.groundtruth, run.result.trajectory);
    json["accuracy"] = AccuracyJson(acc);
    // The keyframes alone and the front end's own poses (before any optimisation).
    const AteResult kf = ComputeAte(sequence.groundtruth, run.result.keyframes);
    const AteResult vo = ComputeAte(sequence.groundtruth, run.result.odometry);
    json["accuracy"]["keyframes_ate_rmse"] = kf.rmse;
    json["accuracy"]["odometry_ate_rmse"] = vo.rmse;
    report << "ATE rmse of the keyframes " << kf.rmse << " m, of the odometry alone " << vo.rmse << " m\n";
    report << "ATE rmse " << acc.ate.rmse << " m over " << acc.ate.pairs << " poses, RPE(1 s) "
           << acc.rpe.trans_rmse << " m / " << acc.rpe.rot_rmse_deg << " deg\n";
    if (!args.plot.empty()) {
      EnsureDirectory(args.plot);
      WriteImageOutput(
          args.plot + "/trajectory.png",
          RenderTrajectoryTopView(
              acc.ate, "lowvis slam " + args.descriptor + ": " + fs::path(args.sequence).filename().string()),
          args.force);
      WriteImageOutput(args.plot + "/errors.png", RenderErrorOverTime(acc.ate, acc.rpe, ""), args.force);
    }
  }
  std::cerr << report.str();
  if (!args.out.empty()) WriteTextOutput(args.out, FormatTumTrajectory(run.result.trajectory), args.force);
  if (!args.keyframes_out.empty()) {
    WriteTextOutput(args.keyframes_out, FormatTumTrajectory(run.result.keyframes), args.force);
  }
  if (!args.odometry_out.empty()) {
    WriteTextOutput(args.odometry_out, FormatTumTrajectory(run.result.odometry), args.force);
  }
  if (!args.json.empty()) WriteJsonOutput(args.json, json, args.force);
  return kExitOk;
}

struct SlamCompareArgs {
  std::vector<std::string> sequences;
  std::string descriptors = "orb,brief,brisk,akaze,sift,bad-256";
  std::string speeds = "0.25,0.5,1,2";
  int runs = 1;
  int max_features = 1000;
  int max_frames = 0;
  std::string camera;
  bool real_time = false;
  std::vector<std::string> set;
  std::string json, plot;
  bool force = false;
};

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

int RunSlamCompare(const SlamCompareArgs& args) {
  RefuseExisting(args.json, args.force);
  SlamCompareOptions o;
  o.descriptors = SplitList(args.descriptors);
  const std::vector<std::string> known = DescriptorExtractorNames();
  for (const std::string& d : o.descriptors) {
    if (std::find(known.begin(), known.end(), d) == known.end()) {
      throw UsageError("--descriptors: unknown descriptor '" + d + "'");
    }
  }
  o.speeds.clear();
  for (const std::string& s : SplitList(args.speeds)) {
    try {
      o.speeds.push_back(std::stod(s));
    } catch (const std::exception&) {
      throw UsageError("--speeds: expected numbers, got '" + s + "'");
    }
  }
  o.runs = args.runs;
  o.max_frames = args.max_frames;
  o.simulated = !args.real_time;
  o.slam.max_features = args.max_features;
  ApplySetOptions(args.set, &o.slam);
  o.log = [](const std::string& line) { std::cerr << line << "\n"; };
  std::vector<RgbdSequence> sequences;
  for (const std::string& dir : args.sequences) sequences.push_back(OpenTumSequence(dir, args.camera));
  const Timer timer;
  const std::vector<SlamCompareRow> rows = CompareSlamDescriptors(sequences, o);
  nlohmann::json json;
  json["command"] = "lowvis slam compare " +
                    [&] {
                      std::string s;
                      for (const std::string& q : args.sequences) s += q + " ";
                      return s;
                    }() +
                    "--descriptors " + args.descriptors + " --speeds " + args.speeds + " --runs " +
                    std::to_string(args.runs) + (args.real_time ? " --real-time" : "");
  json["playback"] = args.real_time ? "real time" : "simulated real time (virtual clock)";
  json["wall_s"] = timer.ElapsedMs() / 1000.0;
  json["rows"] = nlohmann::json::array();
  std::printf("%-28s %-9s %5s %9s %9s %9s %6s %8s %6s %8s %6s\n",
              "sequence",
              "desc",
              "speed",
              "ATE[m]",
              "RPEt[m]",
              "RPEr[deg]",
              "proc",
              "us/kp",
              "inl",
              "repo ms",
              "l/n");
  for (const SlamCompareRow& r : rows) {
    const std::string name = fs::path(r.sequence).filename().string();
    std::printf("%-28s %-9s %5.2f %9.4f %9.4f %9.3f %6.2f %8.2f %6.2f %8.2f %6.2f\n",
                name.c_str(),
                r.descriptor.c_str(),
                r.speed,
                r.ate_rmse_m,
                r.rpe_trans_rmse_m,
                r.rpe_rot_rmse_deg,
                r.processed_share,
                r.summary.extract_us_per_keypoint,
                r.summary.vo_inlier_share,
                r.summary.repository_ms,
                r.summary.links_per_node);
    nlohmann::json row = {{"sequence", r.sequence},
                          {"descriptor", r.descriptor},
                          {"speed", r.speed},
                          {"runs", r.runs},
                          {"ate_rmse_m", r.ate_rmse_m},
                          {"rpe_trans_rmse_m", r.rpe_trans_rmse_m},
                          {"rpe_rot_rmse_deg", r.rpe_rot_rmse_deg},
                          {"processed_share", r.processed_share},
                          {"summary", SummaryJson(r.summary)}};
    json["rows"].push_back(row);
  }
  if (!args.plot.empty()) {
    EnsureDirectory(args.plot);
    // ATE against speed, one series per descriptor, averaged over sequences (Fig. 3).
    PlotSpec spec;
    spec.title = "ATE RMSE vs playback speed (mean over sequences)";
    spec.x_label = "playback speed (x real time)";
    spec.y_label = "ATE RMSE [m]";
    for (const std::string& d : o.descriptors) {
      PlotSeries series;
      series.name = d;
      for (double speed : o.speeds) {
        double sum = 0;
        int n = 0;
        for (const SlamCompareRow& r : rows) {
          if (r.descriptor == d && r.speed == speed && std::isfinite(r.ate_rmse_m)) {
            sum += r.ate_rmse_m;
            ++n;
          }
        }
        series.x.push_back(speed);
        series.y.push_back(n > 0 ? sum / n : std::nan(""));
      }
      spec.series.push_back(series);
    }
    spec.y_min = 0;
    WriteImageOutput(args.plot + "/ate_vs_speed.png", RenderLinePlot(spec), args.force);
  }
  if (!args.json.empty()) WriteJsonOutput(args.json, json, args.force);
  return kExitOk;
}

}  // namespace

std::string DemoSlam(const std::string& samples, const std::string& out, bool force) {
  // A lap of a room textured with the sample photographs, rendered at 15 Hz.
  const std::string dir = (fs::path(out) / "slam_loop").string();
  const RgbdSequenceOptions ro = SmallRoomLoopOptions({samples});
  const Timer render;
  if (!fs::exists(fs::path(dir) / "groundtruth.txt") || force) WriteSyntheticRgbdSequence(dir, ro, true);
  const double render_s = render.ElapsedMs() / 1000;
  const RgbdSequence sequence = OpenTumSequence(dir);
  const SlamRun run = RunSlam(sequence, slam::SlamOptions{});
  const SlamAccuracy acc = EvaluateSlamTrajectory(sequence.groundtruth, run.result.trajectory);
  const AteResult before = ComputeAte(sequence.groundtruth, run.result.odometry);
  WriteImageOutput((fs::path(out) / "slam_loop_trajectory.png").string(),
                   RenderTrajectoryTopView(acc.ate, "lowvis slam orb: a rendered room loop"),
                   force);
  const slam::SlamSummary& s = run.result.summary;
  MarkdownTable t({"frames",
                   "nodes",
                   "links",
                   "loop links",
                   "ATE odometry (cm)",
                   "ATE SLAM (cm)",
                   "RPE 1 s (cm / deg)",
                   "front end ms (median)",
                   "back end ms (median)"});
  t.AddRow({std::to_string(s.frames),
            std::to_string(s.nodes),
            std::to_string(s.links),
            std::to_string(s.loop_closures),
            FormatDouble(100 * before.rmse, 2),
            FormatDouble(100 * acc.ate.rmse, 2),
            FormatDouble(100 * acc.rpe.trans_rmse, 2) + " / " + FormatDouble(acc.rpe.rot_rmse_deg, 2),
            FormatDouble(s.front_end_ms_median, 1),
            FormatDouble(s.back_end_ms_median, 1)});
  return "RGB-D graph SLAM (ORB) on a rendered lap of a room (" + dir + ", rendered in " +
         FormatDouble(render_s, 1) + " s); trajectory in slam_loop_trajectory.png\n\n" + t.ToString();
}

void AddSlamCommand(CLI::App& app, Action* action) {
  CLI::App* slam = app.add_subcommand("slam", "RGB-D graph SLAM (Hartmann et al. 2013) on TUM sequences");
  slam->require_subcommand(1);

  auto run_args = std::make_shared<SlamRunArgs>();
  CLI::App* run = slam->add_subcommand("run", "Run the SLAM on a TUM-layout sequence folder");
  run->add_option("sequence", run_args->sequence, "Sequence folder (rgb.txt, depth.txt)")->required();
  run->add_option("--descriptor", run_args->descriptor, "Descriptor name")
      ->check(CLI::IsMember(DescriptorExtractorNames()));
  run->add_option("--detector", run_args->detector, "Detector (default: the descriptor's; orb-grid for orb)");
  run->add_option("--max-features", run_args->max_features, "Keypoints per frame")
      ->check(CLI::PositiveNumber);
  run->add_option("--camera", run_args->camera, "fr1|fr2|fr3|ros|FILE (default: from the folder name)");
  run->add_option("--speed",
                  run_args->speed,
                  "Play back at S x real time, dropping frames that arrive while busy (default: every frame)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--out", run_args->out, "Trajectory of every frame (TUM format)");
  run->add_option("--keyframes-out", run_args->keyframes_out, "Keyframe trajectory (TUM format)");
  run->add_option("--odometry-out",
                  run_args->odometry_out,
                  "The front end's own poses of the same frames, before any optimisation (TUM format)");
  run->add_option("--json", run_args->json, "Summary JSON (- = stdout)");
  run->add_option(
      "--plot", run_args->plot, "Folder for trajectory.png and errors.png (needs groundtruth.txt)");
  run->add_option("--set", run_args->set, "KEY=VALUE: any SLAM option (see --json's \"options\")");
  run->add_flag("--quiet", run_args->quiet, "No progress bar");
  AddForceFlag(run, &run_args->force);
  run->callback([run_args, action] { *action = [run_args] { return RunSlamRun(*run_args); }; });

  auto cmp = std::make_shared<SlamCompareArgs>();
  CLI::App* compare =
      slam->add_subcommand("compare", "Hartmann et al.'s descriptor comparison (Table I, Fig. 3)");
  compare->add_option("sequences", cmp->sequences, "Sequence folders with groundtruth.txt")->required();
  compare->add_option("--descriptors", cmp->descriptors, "Comma-separated descriptor names");
  compare->add_option("--speeds", cmp->speeds, "Comma-separated playback speeds (0 = every frame)");
  compare->add_option("--runs", cmp->runs, "Runs per cell (median reported)")->check(CLI::PositiveNumber);
  compare->add_option("--max-features", cmp->max_features, "Keypoints per frame")->check(CLI::PositiveNumber);
  compare->add_option("--max-frames", cmp->max_frames, "Only the first N frames of each sequence (0 = all)")
      ->check(CLI::NonNegativeNumber);
  compare->add_option("--camera", cmp->camera, "fr1|fr2|fr3|ros|FILE (default: from each folder)");
  compare->add_option("--set", cmp->set, "KEY=VALUE: any SLAM option, for every run");
  compare->add_flag("--real-time", cmp->real_time, "Sleep to real time instead of the virtual clock");
  compare->add_option("--json", cmp->json, "Table as JSON (- = stdout)");
  compare->add_option("--plot", cmp->plot, "Folder for ate_vs_speed.png");
  AddForceFlag(compare, &cmp->force);
  compare->callback([cmp, action] { *action = [cmp] { return RunSlamCompare(*cmp); }; });

  AddSlamEvalCommand(*slam, action);
}

}  // namespace lowvis::cli
