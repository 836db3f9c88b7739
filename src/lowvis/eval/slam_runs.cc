#include "lowvis/eval/slam_runs.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <thread>

#include "lowvis/core/error.h"
#include "lowvis/core/timer.h"

namespace lowvis {

void SlamRunOptions::Validate() const {
  LOWVIS_CHECK_ARG(speed >= 0 && std::isfinite(speed), "speed", "a finite value >= 0", speed);
  LOWVIS_CHECK_ARG(max_frames >= 0, "max_frames", ">= 0", max_frames);
}

void SlamCompareOptions::Validate() const {
  LOWVIS_CHECK_ARG(!descriptors.empty(), "descriptors", "at least one", "none");
  LOWVIS_CHECK_ARG(!speeds.empty(), "speeds", "at least one", "none");
  for (double s : speeds) {
    LOWVIS_CHECK_ARG(s >= 0 && std::isfinite(s), "speeds", "finite values >= 0", s);
  }
  LOWVIS_CHECK_ARG(runs >= 1, "runs", ">= 1", runs);
  LOWVIS_CHECK_ARG(max_frames >= 0, "max_frames", ">= 0", max_frames);
  slam.Validate();
}

namespace {

slam::RgbdFrame LoadFrame(const RgbdFrameFiles& files) {
  RgbdImages images = LoadTumFrame(files);
  slam::RgbdFrame frame;
  frame.timestamp = files.rgb_timestamp;
  frame.depth_timestamp = files.depth_timestamp;
  frame.image = std::move(images.bgr);
  frame.depth_m = std::move(images.depth_m);
  return frame;
}

// Loads frames 0..count-1 in a thread, at most kAhead ahead of the consumer.
class Prefetcher {
 public:
  Prefetcher(const RgbdSequence& sequence, int count) : sequence_(sequence), count_(count) {
    if (count_ > 0) thread_ = std::thread([this] { Run(); });
  }
  ~Prefetcher() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      cv_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
  }
  Prefetcher(const Prefetcher&) = delete;
  Prefetcher& operator=(const Prefetcher&) = delete;

  // Frame i (in order); rethrows the loader's IoError.
  slam::RgbdFrame Take(int i) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this, i] { return loaded_.count(i) != 0 || error_; });
    if (loaded_.count(i) == 0) std::rethrow_exception(error_);
    slam::RgbdFrame f = std::move(loaded_[i]);
    loaded_.erase(i);
    taken_ = i + 1;
    cv_.notify_all();
    return f;
  }

 private:
  static constexpr int kAhead = 16;
  void Run() {
    for (int i = 0; i < count_; ++i) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [this, i] { return stop_ || i - taken_ < kAhead; });
        if (stop_) return;
      }
      try {
        slam::RgbdFrame f = LoadFrame(sequence_.frames[static_cast<size_t>(i)]);
        std::lock_guard<std::mutex> lock(mutex_);
        loaded_[i] = std::move(f);
        cv_.notify_all();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::current_exception();
        cv_.notify_all();
        return;
      }
    }
  }
  const RgbdSequence& sequence_;
  const int count_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int, slam::RgbdFrame> loaded_;
  int taken_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace

SlamRun RunSlam(const RgbdSequence& sequence,
                const slam::SlamOptions& options,
                const SlamRunOptions& run_options) {
  run_options.Validate();
  slam::SlamSystem system(options, sequence.camera);
  const int total = run_options.max_frames > 0
                        ? std::min<int>(run_options.max_frames, static_cast<int>(sequence.frames.size()))
                        : static_cast<int>(sequence.frames.size());
  SlamRun run;
  const Timer wall;
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  const double t0 = total > 0 ? sequence.frames[0].rgb_timestamp : 0;
  // Real-time playback reads the frames ahead in a thread of its own, as a
  // camera driver delivers them: decoding must not hold up the clock.
  const bool real_time = run_options.speed > 0 && !run_options.simulated;
  Prefetcher prefetch(sequence, real_time ? total : 0);
  double virtual_free = -1;  // simulated: when the front end is free (s after t0 / speed)
  int processed = 0;
  for (int i = 0; i < total; ++i) {
    const RgbdFrameFiles& files = sequence.frames[static_cast<size_t>(i)];
    const double arrival = run_options.speed > 0 ? (files.rgb_timestamp - t0) / run_options.speed : 0;
    if (run_options.speed == 0) {
      system.Process(LoadFrame(files));
      ++processed;
    } else if (run_options.simulated) {
      if (arrival >= virtual_free) {
        system.Process(LoadFrame(files));
        virtual_free = arrival + system.WaitForFrontEnd() / 1000.0;
        ++processed;
      } else {
        system.RecordDropped(files.rgb_timestamp);
      }
    } else {
      slam::RgbdFrame frame = prefetch.Take(i);  // loaded ahead by the prefetch thread
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(arrival)));
      if (system.TrySubmit(std::move(frame))) ++processed;
    }
    if (run_options.progress) run_options.progress(i + 1, total, processed);
  }
  run.result = system.Finish();
  run.wall_s = wall.ElapsedMs() / 1000.0;
  return run;
}

SlamAccuracy EvaluateSlamTrajectory(const Trajectory& groundtruth, const Trajectory& estimate) {
  SlamAccuracy a;
  a.ate = ComputeAte(groundtruth, estimate);
  a.rpe = ComputeRpe(groundtruth, estimate);
  return a;
}

std::vector<SlamCompareRow> CompareSlamDescriptors(const std::vector<RgbdSequence>& sequences,
                                                   const SlamCompareOptions& options) {
  options.Validate();
  for (const RgbdSequence& s : sequences) {
    if (s.groundtruth.empty()) throw IoError(s.dir + "/groundtruth.txt", "missing or empty");
  }
  std::vector<SlamCompareRow> rows;
  for (const RgbdSequence& sequence : sequences) {
    for (const std::string& descriptor : options.descriptors) {
      slam::SlamOptions so = options.slam;
      so.descriptor = descriptor;
      for (double speed : options.speeds) {
        struct One {
          double ate, rpe_t, rpe_r, share;
          slam::SlamSummary summary;
        };
        std::vector<One> runs;
        for (int r = 0; r < options.runs; ++r) {
          SlamRunOptions ro;
          ro.speed = speed;
          ro.simulated = options.simulated;
          ro.max_frames = options.max_frames;
          const SlamRun run = RunSlam(sequence, so, ro);
          const SlamAccuracy acc = EvaluateSlamTrajectory(sequence.groundtruth, run.result.trajectory);
          const slam::SlamSummary& s = run.result.summary;
          runs.push_back({acc.ate.rmse,
                          acc.rpe.trans_rmse,
                          acc.rpe.rot_rmse_deg,
                          s.frames > 0 ? static_cast<double>(s.processed) / s.frames : 0,
                          s});
        }
        std::sort(runs.begin(), runs.end(), [](const One& a, const One& b) {
          // NaN (no pose compared) sorts last.
          if (std::isnan(a.ate)) return false;
          if (std::isnan(b.ate)) return true;
          return a.ate < b.ate;
        });
        const One& m = runs[runs.size() / 2];
        SlamCompareRow row;
        row.sequence = sequence.dir;
        row.descriptor = descriptor;
        row.speed = speed;
        row.runs = options.runs;
        row.ate_rmse_m = m.ate;
        row.rpe_trans_rmse_m = m.rpe_t;
        row.rpe_rot_rmse_deg = m.rpe_r;
        row.processed_share = m.share;
        row.summary = m.summary;
        rows.push_back(row);
        if (options.log) {
          options.log(sequence.dir + " " + descriptor + " speed " + std::to_string(speed) + ": ATE " +
                      std::to_string(m.ate) + " m");
        }
      }
    }
  }
  return rows;
}

}  // namespace lowvis
