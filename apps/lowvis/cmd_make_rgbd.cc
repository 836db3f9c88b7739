// lowvis make-rgbd: a synthetic RGB-D sequence in the TUM layout (a textured
// room ray-cast along a real TUM trajectory or a generated loop).
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/eval/rgbd_synthetic.h"
#include "lowvis/eval/tum.h"

namespace lowvis::cli {
namespace {

struct MakeRgbdArgs {
  std::string out;
  std::string trajectory;
  bool loop_room = false;
  double seconds = 0;
  double rate = 30;
  std::vector<std::string> textures;
  uint64_t seed = 1;
  bool motion_blur = false;
  bool exposure_jitter = false;
  bool fr1_distortion = false;
  bool force = false;
};

int RunMakeRgbd(const MakeRgbdArgs& args) {
  if (args.trajectory.empty() == !args.loop_room) {
    throw UsageError("expected exactly one of --trajectory FILE and --loop-room");
  }
  auto text = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  if (!(args.seconds >= 0)) throw UsageError("--seconds: expected >= 0, got " + text(args.seconds));
  if (!(args.rate > 0)) throw UsageError("--rate: expected > 0, got " + text(args.rate));
  RgbdSequenceOptions options;
  options.loop_room = args.loop_room;
  if (!args.loop_room) {
    options.trajectory = ReadTumTrajectory(args.trajectory);
    options.source_name = "lowvis make-rgbd --trajectory " + args.trajectory;
  } else {
    options.source_name = "lowvis make-rgbd --loop-room";
  }
  options.seconds = args.seconds;
  options.rate_hz = args.rate;
  options.textures = args.textures;
  options.seed = args.seed;
  options.motion_blur = args.motion_blur;
  options.exposure_jitter = args.exposure_jitter;
  options.fr1_distortion = args.fr1_distortion;
  try {
    options.Validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const RgbdSequenceSummary s = WriteSyntheticRgbdSequence(args.out, options, args.force);
  char line[512];
  std::snprintf(line,
                sizeof(line),
                "%s: %d frames (%.1f s at %g Hz), room %.1fx%.1fx%.1f m with %d boxes, %d textures, "
                "depth valid %.0f %% (median %.2f m), %.1f ms/frame render, %.1f s total (seed %llu)\n",
                s.dir.c_str(),
                s.frames,
                s.seconds,
                args.rate,
                s.room_size.x(),
                s.room_size.y(),
                s.room_size.z(),
                s.boxes,
                s.textures,
                100.0 * s.valid_depth_fraction,
                s.median_depth_m,
                s.render_ms_per_frame,
                s.total_s,
                static_cast<unsigned long long>(args.seed));
  std::cout << line;
  return kExitOk;
}

}  // namespace

void AddMakeRgbdCommand(CLI::App& app, Action* action) {
  auto args = std::make_shared<MakeRgbdArgs>();
  CLI::App* cmd = app.add_subcommand(
      "make-rgbd",
      "Render a synthetic RGB-D sequence in the TUM layout: a room textured with real photographs, "
      "ray-cast along a TUM trajectory or a loop, with Kinect-like depth (fr1 intrinsics without "
      "distortion, written to camera.txt, which the TUM reader picks up)");
  cmd->add_option("--out", args->out, "Output sequence folder")->required();
  cmd->add_option("--trajectory", args->trajectory, "TUM ground-truth trajectory to follow (world z up)");
  cmd->add_flag("--loop-room", args->loop_room, "Go once round a generated loop that returns to its start");
  cmd->add_option(
         "--seconds", args->seconds, "Length in seconds (0 = the whole trajectory, or one lap at 0.4 m/s)")
      ->capture_default_str();
  cmd->add_option("--rate", args->rate, "Frame rate in Hz")->capture_default_str();
  cmd->add_option("--textures",
                  args->textures,
                  "Texture image files or directories (default: $LOWVIS_DATA/yorkurban and opencv-doc's "
                  "examples/data)");
  cmd->add_option("--seed", args->seed, "Seed of the scene, noise and jitter")->capture_default_str();
  cmd->add_flag("--motion-blur", args->motion_blur, "Average 5 sub-frame renders over a 20 ms exposure");
  cmd->add_flag("--exposure-jitter", args->exposure_jitter, "Auto-exposure-like gain changes (0.75..1.3)");
  cmd->add_flag("--fr1-distortion",
                args->fr1_distortion,
                "Render through the fr1 lens distortion (camera.txt then holds it; the default is none)");
  AddForceFlag(cmd, &args->force);
  cmd->callback([args, action] { *action = [args] { return RunMakeRgbd(*args); }; });
}

}  // namespace lowvis::cli
