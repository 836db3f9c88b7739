// The SLAM run over a TUM-layout sequence and the descriptor comparison of
// Hartmann et al. (ECMR 2013): the loop the CLI (`lowvis slam run`,
// `lowvis slam compare`), the demo and the report share.
//
// Playback:
//  - speed 0: every frame is processed (the caller waits for the front end);
//  - speed S > 0, real time: frame i is handed over at wall time
//    (t_i - t_0) / S after the start; a frame that arrives while the front
//    end is busy is dropped (what real time means, and what the paper
//    measures). Loading the next frame overlaps the wait.
//  - speed S > 0, simulated: the same rule on a virtual clock driven by the
//    measured front-end time of each processed frame (frame i is processed
//    iff it arrives after the front end finished the previous processed
//    frame). No sleeping, so a comparison over many speeds runs at the cost
//    of the processed frames only; the front end is assumed to have its
//    core to itself, as on the 2-core machines of the paper.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "lowvis/eval/trajectory_metrics.h"
#include "lowvis/eval/tum.h"
#include "lowvis/slam/slam_system.h"

namespace lowvis {

struct SlamRunOptions {
  double speed = 0;        // 0: every frame; > 0: playback speed (times real time)
  bool simulated = false;  // speed > 0: virtual clock instead of sleeping
  int max_frames = 0;      // 0: all frames; > 0: the first max_frames
  // Called after each frame is handed over or dropped: (frames done, total,
  // frames processed). May be empty.
  std::function<void(int, int, int)> progress;
  void Validate() const;
};

struct SlamRun {
  slam::SlamResult result;
  double wall_s = 0;  // playback wall time
};

// Runs the SLAM on a sequence (IoError naming the file for a frame that
// cannot be loaded).
SlamRun RunSlam(const RgbdSequence& sequence,
                const slam::SlamOptions& options,
                const SlamRunOptions& run_options = {});

// One row of the comparison: a descriptor at a speed on a sequence (medians
// over the runs).
struct SlamCompareRow {
  std::string sequence;
  std::string descriptor;
  double speed = 0;  // 0: every frame
  int runs = 0;
  double ate_rmse_m = 0, rpe_trans_rmse_m = 0, rpe_rot_rmse_deg = 0;
  double processed_share = 0;  // processed / frames
  slam::SlamSummary summary;   // of the median-ATE run
};

struct SlamCompareOptions {
  std::vector<std::string> descriptors = {"orb", "brief", "brisk", "akaze", "sift", "bad-256"};
  std::vector<double> speeds = {0.25, 0.5, 1, 2};
  int runs = 1;
  bool simulated = true;  // see SlamRunOptions
  int max_frames = 0;
  slam::SlamOptions slam;                       // its descriptor is replaced per row
  std::function<void(const std::string&)> log;  // one line per finished row (may be empty)
  void Validate() const;
};

// Every sequence x descriptor x speed; each sequence needs a ground truth.
std::vector<SlamCompareRow> CompareSlamDescriptors(const std::vector<RgbdSequence>& sequences,
                                                   const SlamCompareOptions& options);

// ATE and RPE (1 s, the TUM tools' defaults) of a SLAM trajectory.
struct SlamAccuracy {
  AteResult ate;
  RpeResult rpe;
};
SlamAccuracy EvaluateSlamTrajectory(const Trajectory& groundtruth, const Trajectory& estimate);

}  // namespace lowvis
