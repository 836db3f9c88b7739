// The SLAM on rendered sequences (lowvis make-rgbd's renderer, opencv-doc
// photographs as textures, so no data set is needed): a loop around a room
// is found and closed, and closing it lowers the ATE; a run gives the same
// trajectory twice; playback at a speed the front end cannot keep up with
// drops frames.
#include "lowvis/eval/slam_runs.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "lowvis/eval/rgbd_synthetic.h"
#include "lowvis/eval/trajectory_metrics.h"
#include "lowvis/eval/tum.h"

namespace lowvis {
namespace {
namespace fs = std::filesystem;

const char* kOpencvDoc = "/usr/share/doc/opencv-doc/examples/data";

// A loop of the room, rendered once per test process into a folder of its
// own (CTest runs the tests of this binary as parallel processes), removed
// at exit.
struct RenderedLoop {
  std::string dir;
  RgbdSequence seq;
  ~RenderedLoop() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

const RgbdSequence& LoopSequence() {
  static const RenderedLoop loop = [] {
    RenderedLoop r;
    r.dir = (fs::temp_directory_path() / ("lowvis_slam_loop_test_" + std::to_string(::getpid()))).string();
    const std::string& dir = r.dir;
    const RgbdSequenceOptions o = SmallRoomLoopOptions({kOpencvDoc});
    WriteSyntheticRgbdSequence(dir, o, true);
    r.seq = OpenTumSequence(dir);
    return r;
  }();
  return loop.seq;
}

TEST(SlamOnSyntheticLoop, TheLoopIsClosedAndClosingItLowersTheAte) {
  const RgbdSequence& seq = LoopSequence();
  ASSERT_GT(seq.frames.size(), 100u);
  slam::SlamOptions o;
  o.proximity_candidates = 0;  // appearance-only loops, as the paper: the repository must find it
  const SlamRun run = RunSlam(seq, o);
  const slam::SlamResult& r = run.result;
  EXPECT_EQ(r.trajectory.size(), seq.frames.size());
  // A loop link: one between nodes far apart in time (the start and the end).
  int loop_links = 0;
  for (const slam::LinkState& l : r.links) {
    const double dt = std::abs(r.keyframes[l.link.to].timestamp - r.keyframes[l.link.from].timestamp);
    if (l.active && dt > 0.5 * (seq.frames.back().rgb_timestamp - seq.frames.front().rgb_timestamp)) {
      ++loop_links;
    }
  }
  EXPECT_GE(loop_links, 1);
  const double before = ComputeAte(seq.groundtruth, r.odometry).rmse;
  const double after = ComputeAte(seq.groundtruth, r.trajectory).rmse;
  std::printf("synthetic loop: ATE %.4f m before closing (odometry), %.4f m after; %d loop links\n",
              before,
              after,
              loop_links);
  // Closing the loop lowers the ATE (measured: 0.58 -> 0.34 cm; the rendered
  // loop gives the front end little drift to correct, see BENCHMARKS.md).
  EXPECT_LT(after, 0.7 * before);
}

TEST(SlamOnSyntheticLoop, TwoRunsGiveTheSameTrajectory) {
  const RgbdSequence& seq = LoopSequence();
  slam::SlamOptions o;
  SlamRunOptions ro;
  ro.max_frames = 60;
  const SlamRun a = RunSlam(seq, o, ro);
  const SlamRun b = RunSlam(seq, o, ro);
  ASSERT_EQ(a.result.trajectory.size(), b.result.trajectory.size());
  for (size_t i = 0; i < a.result.trajectory.size(); ++i) {
    EXPECT_TRUE(a.result.trajectory[i].world_from_cam.matrix() ==
                b.result.trajectory[i].world_from_cam.matrix())
        << "frame " << i;
  }
}

TEST(SlamOnSyntheticLoop, PlaybackFasterThanTheFrontEndDropsFrames) {
  const RgbdSequence& seq = LoopSequence();
  slam::SlamOptions o;
  SlamRunOptions ro;
  ro.max_frames = 60;
  ro.speed = 50;  // 750 frames per second: no front end keeps up
  ro.simulated = true;
  const SlamRun run = RunSlam(seq, o, ro);
  const slam::SlamSummary& s = run.result.summary;
  EXPECT_EQ(s.frames, 60);
  EXPECT_GT(s.dropped, 30);
  EXPECT_EQ(s.processed + s.dropped, s.frames);
  // The real clock: how many frames it keeps depends on this machine's
  // speed, so only the bookkeeping is asserted (every frame processed or
  // dropped, a pose for every processed frame after the first node).
  ro.simulated = false;
  ro.speed = 10;
  const SlamRun real = RunSlam(seq, o, ro);
  std::printf("real time at 10x: %d of 60 processed\n", real.result.summary.processed);
  EXPECT_GE(real.result.summary.processed, 1);
  EXPECT_EQ(real.result.trajectory.size(), static_cast<size_t>(real.result.summary.processed));
  EXPECT_EQ(real.result.summary.processed + real.result.summary.dropped, 60);
}

}  // namespace
}  // namespace lowvis
