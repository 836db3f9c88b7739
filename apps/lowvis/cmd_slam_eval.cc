// lowvis slam eval: ATE and RPE of a TUM trajectory against the ground truth,
// as the TUM RGB-D tools (evaluate_ate.py, evaluate_rpe.py --fixed_delta)
// compute them, with a top-view and an error-over-time plot.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/eval/trajectory_metrics.h"
#include "lowvis/eval/trajectory_plot.h"
#include "lowvis/eval/tum.h"

namespace lowvis::cli {
namespace {
namespace fs = std::filesystem;

struct SlamEvalArgs {
  std::string trajectory;
  std::string groundtruth;
  std::string json;
  std::string plot;
  double rpe_delta = 1;
  std::string rpe_unit = "s";
  double max_difference = 0.02;
  double offset = 0;
  bool force = false;
};

// NaN (no pairs) as JSON null.
nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Through std::cout (not printf), so that StdoutToStderr moves it with "--json -".
void PrintLine(const std::string& key, double v, const char* unit) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%f", v);
  std::cout << key << " " << buf << " " << unit << "\n";
}

void PrintRpe(const char* prefix, const RpeResult& r) {
  const std::string p(prefix);
  std::cout << p << ".compared_pose_pairs " << r.pairs << " pairs\n";
  PrintLine(p + ".translational_error.rmse", r.trans_rmse, "m");
  PrintLine(p + ".translational_error.mean", r.trans_mean, "m");
  PrintLine(p + ".translational_error.median", r.trans_median, "m");
  PrintLine(p + ".translational_error.std", r.trans_std, "m");
  PrintLine(p + ".translational_error.min", r.trans_min, "m");
  PrintLine(p + ".translational_error.max", r.trans_max, "m");
  PrintLine(p + ".rotational_error.rmse", r.rot_rmse_deg, "deg");
  PrintLine(p + ".rotational_error.mean", r.rot_mean_deg, "deg");
  PrintLine(p + ".rotational_error.median", r.rot_median_deg, "deg");
  PrintLine(p + ".rotational_error.max", r.rot_max_deg, "deg");
}

nlohmann::json RpeJson(const RpeResult& r) {
  return {{"pairs", r.pairs},
          {"trans_rmse", Num(r.trans_rmse)},
          {"trans_mean", Num(r.trans_mean)},
          {"trans_median", Num(r.trans_median)},
          {"trans_max", Num(r.trans_max)},
          {"trans_std", Num(r.trans_std)},
          {"trans_min", Num(r.trans_min)},
          {"rot_rmse_deg", Num(r.rot_rmse_deg)},
          {"rot_mean_deg", Num(r.rot_mean_deg)},
          {"rot_median_deg", Num(r.rot_median_deg)},
          {"rot_max_deg", Num(r.rot_max_deg)}};
}

int RunSlamEval(const SlamEvalArgs& args) {
  RpeUnit unit;
  try {
    unit = ParseRpeUnit(args.rpe_unit);
  } catch (const std::invalid_argument&) {
    throw UsageError("--rpe-unit: expected s, f, m, deg or rad, got '" + args.rpe_unit + "'");
  }
  if (!(std::isfinite(args.rpe_delta) && args.rpe_delta > 0)) {
    throw UsageError("--rpe-delta: expected a value > 0, got " + std::to_string(args.rpe_delta));
  }
  if (!(std::isfinite(args.max_difference) && args.max_difference >= 0)) {
    throw UsageError("--max-difference: expected a value >= 0, got " + std::to_string(args.max_difference));
  }
  if (!std::isfinite(args.offset)) throw UsageError("--offset: expected a finite value");
  const std::string traj_png = args.plot.empty() ? "" : (fs::path(args.plot) / "trajectory.png").string();
  const std::string errors_png = args.plot.empty() ? "" : (fs::path(args.plot) / "errors.png").string();
  for (const std::string& out : {traj_png, errors_png}) {
    if (!out.empty() && !args.force && fs::exists(out))
      throw IoError(out, "exists (pass --force to replace it)");
  }
  if (!args.json.empty() && args.json != "-" && !args.force && fs::exists(args.json)) {
    throw IoError(args.json, "exists (pass --force to replace it)");
  }

  const Trajectory estimate = ReadTumTrajectory(args.trajectory);
  const Trajectory groundtruth = ReadTumTrajectory(args.groundtruth);
  if (estimate.empty()) throw IoError(args.trajectory, "holds no poses");
  if (groundtruth.empty()) throw IoError(args.groundtruth, "holds no poses");

  AteOptions ate_options;
  ate_options.offset = args.offset;
  ate_options.max_difference = args.max_difference;
  const AteResult ate = ComputeAte(groundtruth, estimate, ate_options);
  if (ate.pairs == 0) {
    throw IoError(args.trajectory,
                  "no pose is within --max-difference " + std::to_string(args.max_difference) +
                      " s of a pose of " + args.groundtruth + " (check the files and --offset)");
  }
  RpeOptions rpe_options;
  rpe_options.delta = args.rpe_delta;
  rpe_options.unit = unit;
  rpe_options.offset = args.offset;
  const RpeResult rpe = ComputeRpe(groundtruth, estimate, rpe_options);
  // Per frame as well (evaluate_rpe.py --fixed_delta --delta 1 --delta_unit f).
  RpeOptions frame_options = rpe_options;
  frame_options.delta = 1;
  frame_options.unit = RpeUnit::kFrames;
  const RpeResult rpe_frame = ComputeRpe(groundtruth, estimate, frame_options);

  {
    StdoutToStderr to_stderr(args.json == "-");
    std::cout << "compared_pose_pairs " << ate.pairs << " pairs\n";
    PrintLine("absolute_translational_error.rmse", ate.rmse, "m");
    PrintLine("absolute_translational_error.mean", ate.mean, "m");
    PrintLine("absolute_translational_error.median", ate.median, "m");
    PrintLine("absolute_translational_error.std", ate.std, "m");
    PrintLine("absolute_translational_error.min", ate.min, "m");
    PrintLine("absolute_translational_error.max", ate.max, "m");
    char delta_text[64];
    std::snprintf(delta_text, sizeof(delta_text), "%g", args.rpe_delta);
    std::cout << "# RPE as evaluate_rpe.py --fixed_delta --delta " << delta_text << " --delta_unit "
              << RpeUnitName(unit) << "\n";
    PrintRpe("rpe", rpe);
    std::cout << "# RPE as evaluate_rpe.py --fixed_delta --delta 1 --delta_unit f\n";
    PrintRpe("rpe_per_frame", rpe_frame);
    std::cout.flush();
  }

  if (!args.plot.empty()) {
    EnsureDirectory(args.plot);
    const std::string name = fs::path(args.trajectory).filename().string();
    WriteImageOutput(traj_png, RenderTrajectoryTopView(ate, "ATE of " + name), args.force);
    char label[96];
    std::snprintf(
        label, sizeof(label), "RPE translational, delta %g %s", args.rpe_delta, RpeUnitName(unit).c_str());
    WriteImageOutput(errors_png, RenderErrorOverTime(ate, rpe, "Errors of " + name, label), args.force);
    std::cerr << "wrote " << traj_png << " and " << errors_png << "\n";
  }

  if (!args.json.empty()) {
    nlohmann::json rpe_json = RpeJson(rpe);
    rpe_json["delta_s"] =
        unit == RpeUnit::kSeconds ? nlohmann::json(args.rpe_delta) : nlohmann::json(nullptr);
    rpe_json["delta"] = args.rpe_delta;
    rpe_json["unit"] = RpeUnitName(unit);
    const nlohmann::json j = {{"trajectory", args.trajectory},
                              {"groundtruth", args.groundtruth},
                              {"estimate_poses", estimate.size()},
                              {"groundtruth_poses", groundtruth.size()},
                              {"max_difference", args.max_difference},
                              {"offset", args.offset},
                              {"pairs", ate.pairs},
                              {"ate",
                               {{"rmse", Num(ate.rmse)},
                                {"mean", Num(ate.mean)},
                                {"median", Num(ate.median)},
                                {"std", Num(ate.std)},
                                {"min", Num(ate.min)},
                                {"max", Num(ate.max)}}},
                              {"rpe", rpe_json},
                              {"rpe_per_frame", RpeJson(rpe_frame)}};
    WriteJsonOutput(args.json, j, args.force);
  }
  return kExitOk;
}

}  // namespace

void AddSlamEvalCommand(CLI::App& slam, Action* action) {
  auto args = std::make_shared<SlamEvalArgs>();
  CLI::App* eval = slam.add_subcommand(
      "eval",
      "ATE and RPE of a TUM trajectory against the ground truth, as the TUM RGB-D tools compute them");
  eval->add_option("TRAJ", args->trajectory, "Estimated trajectory (TUM: timestamp tx ty tz qx qy qz qw)")
      ->required();
  eval->add_option("GROUNDTRUTH", args->groundtruth, "Ground-truth trajectory (TUM format)")->required();
  eval->add_option("--json", args->json, "Write {pairs, ate, rpe, ...} as JSON to FILE or '-'");
  eval->add_option("--plot", args->plot, "Write trajectory.png and errors.png into DIR");
  eval->add_option("--rpe-delta", args->rpe_delta, "RPE pair distance, in --rpe-unit")->capture_default_str();
  eval->add_option("--rpe-unit", args->rpe_unit, "Unit of --rpe-delta: s, f, m, deg or rad")
      ->capture_default_str();
  eval->add_option("--max-difference", args->max_difference, "ATE association window in seconds (strict)")
      ->capture_default_str();
  eval->add_option("--offset", args->offset, "Seconds added to the estimate's timestamps")
      ->capture_default_str();
  AddForceFlag(eval, &args->force);
  eval->callback([args, action] { *action = [args] { return RunSlamEval(*args); }; });
}

}  // namespace lowvis::cli
