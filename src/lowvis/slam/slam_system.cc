#include "lowvis/slam/slam_system.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "lowvis/core/error.h"
#include "lowvis/core/timer.h"
#include "lowvis/geometry/rigid_transform.h"

namespace lowvis::slam {

namespace {

std::string ResolveDetector(const SlamOptions& o) {
  if (!o.detector.empty()) return o.detector;
  const std::string d = DefaultDetectorFor(o.descriptor);
  return d == "orb" ? "orb-grid" : d;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

Eigen::Matrix<double, 6, 6> DiagonalInformation(double sigma_m, double sigma_deg) {
  Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Zero();
  const double sr = sigma_deg * M_PI / 180.0;
  for (int i = 0; i < 3; ++i) info(i, i) = 1.0 / (sigma_m * sigma_m);
  for (int i = 3; i < 6; ++i) info(i, i) = 1.0 / (sr * sr);
  return info;
}

}  // namespace

void SlamOptions::Validate() const {
  LOWVIS_CHECK_ARG(max_features >= 1, "max_features", ">= 1", max_features);
  depth.Validate();
  odometry.Validate();
  keyframes.Validate();
  links.Validate();
  loops.Validate();
  graph.Validate();
  LOWVIS_CHECK_ARG(window_links >= 0, "window_links", ">= 0", window_links);
  LOWVIS_CHECK_ARG(proximity_candidates >= 0, "proximity_candidates", ">= 0", proximity_candidates);
  LOWVIS_CHECK_ARG(proximity_m > 0, "proximity_m", "> 0", proximity_m);
  LOWVIS_CHECK_ARG(proximity_deg > 0, "proximity_deg", "> 0", proximity_deg);
  LOWVIS_CHECK_ARG(fallback_sigma_m > 0, "fallback_sigma_m", "> 0", fallback_sigma_m);
  LOWVIS_CHECK_ARG(fallback_sigma_deg > 0, "fallback_sigma_deg", "> 0", fallback_sigma_deg);
  LOWVIS_CHECK_ARG(max_lost_frames >= 1, "max_lost_frames", ">= 1", max_lost_frames);
}

SlamSystem::SlamSystem(const SlamOptions& options, const PinholeCamera& camera)
    : options_(options),
      camera_(camera),
      detector_(CreateKeypointDetector(ResolveDetector(options), options.max_features)),
      extractor_(CreateDescriptorExtractor(options.descriptor, ResolveDetector(options))),
      norm_(extractor_->Norm()),
      odometry_(options.odometry, camera, extractor_->Norm()),
      graph_(options.graph),
      loops_(options.loops, extractor_->DescriptorType() == CV_8U) {
  options_.Validate();
  camera_.Validate();
  if (options_.threaded) {
    front_thread_ = std::thread([this] { FrontEndLoop(); });
    back_thread_ = std::thread([this] { BackEndLoop(); });
  }
}

SlamSystem::~SlamSystem() {
  if (!finished_) {
    try {
      Finish();
    } catch (...) {  // a destructor must not throw; the result is discarded anyway
    }
  }
}

void SlamSystem::Process(RgbdFrame frame) {
  LOWVIS_CHECK_ARG(!finished_, "SlamSystem", "a system that is not finished", "finished");
  if (!options_.threaded) {
    RunFrontEnd(frame);
    while (!node_queue_.empty()) {
      NodeMessage m = std::move(node_queue_.front());
      node_queue_.pop_front();
      RunBackEnd(m);
    }
    return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return !pending_.has_value(); });
  pending_ = std::move(frame);
  cv_.notify_all();
}

bool SlamSystem::TrySubmit(RgbdFrame frame) {
  LOWVIS_CHECK_ARG(!finished_, "SlamSystem", "a system that is not finished", "finished");
  if (!options_.threaded) {
    Process(std::move(frame));
    return true;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  if (pending_.has_value() || front_busy_) {
    RecordDropped(frame.timestamp);
    return false;
  }
  pending_ = std::move(frame);
  cv_.notify_all();
  return true;
}

double SlamSystem::WaitForFrontEnd() {
  if (options_.threaded) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return !pending_.has_value() && !front_busy_; });
  }
  return frames_.empty() ? 0.0 : frames_.back().front_end_ms;
}

void SlamSystem::RecordDropped(double timestamp) {
  SlamFrame dropped;
  dropped.timestamp = timestamp;
  dropped_.push_back(dropped);
}

void SlamSystem::RunAndClearBusy(const std::function<void()>& work, bool* busy) {
  try {
    work();
  } catch (...) {  // kept for Finish, which rethrows it on the caller's thread
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  *busy = false;
  cv_.notify_all();
}

void SlamSystem::FrontEndLoop() {
  for (;;) {
    RgbdFrame frame;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return pending_.has_value() || stopping_; });
      if (!pending_.has_value()) return;  // stopping with nothing left
      frame = std::move(*pending_);
      pending_.reset();
      front_busy_ = true;
      cv_.notify_all();
    }
    RunAndClearBusy([&] { RunFrontEnd(frame); }, &front_busy_);
  }
}

void SlamSystem::BackEndLoop() {
  for (;;) {
    NodeMessage node;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return !node_queue_.empty() || (stopping_ && front_done_); });
      if (node_queue_.empty()) return;
      node = std::move(node_queue_.front());
      node_queue_.pop_front();
      back_busy_ = true;
    }
    RunAndClearBusy([&] { RunBackEnd(node); }, &back_busy_);
  }
}

void SlamSystem::RunFrontEnd(const RgbdFrame& input) {
  const Timer timer;
  SlamFrame record;
  record.timestamp = input.timestamp;
  record.processed = true;
  // The depth camera's pose in the image's frame from the last velocity.
  std::optional<Eigen::Isometry3d> cam_from_depth;
  const double lag = input.depth_timestamp - input.timestamp;
  if (options_.compensate_depth_delay && std::isfinite(lag) && std::abs(lag) > 1e-4 && tracked_run_ >= 2) {
    const double dt = previous_[1].timestamp - previous_[0].timestamp;
    if (dt > 0 && dt < 0.2 && input.timestamp - previous_[1].timestamp < 0.2) {
      const Eigen::Isometry3d motion = previous_[0].world_from_cam.inverse() * previous_[1].world_from_cam;
      cam_from_depth = Interpolate(Eigen::Isometry3d::Identity(), motion, lag / dt);
    }
  }
  auto features = std::make_shared<FrameFeatures>(ExtractFrameFeatures(
      input, camera_, *detector_, *extractor_, options_.depth, cam_from_depth ? &*cam_from_depth : nullptr));
  record.keypoints = static_cast<int>(features->keypoints.size());
  record.extract_ms = features->extract_ms;
  const std::shared_ptr<const FrameFeatures> frame = features;
  OdometryResult r = odometry_.Track(frame);
  record.state = r.state;
  bool restart = false;
  if (!r.tracked()) {
    if (lost_run_ == 0 && last_node_ >= 0) ++losses_;
    ++lost_run_;
    if (last_node_ >= 0 && lost_run_ >= options_.max_lost_frames &&
        frame->num_with_depth >= options_.odometry.pnp.min_inliers) {
      // Restart: this frame starts a new stretch at the last pose, linked to
      // the graph by a weak guess that loop links can correct.
      r.world_from_cam = odometry_.Restart(frame);
      restart = true;
      ++restarts_;
      lost_run_ = 0;
      record.state.reason += "; tracking restarted";
    }
  } else {
    lost_run_ = 0;
  }
  if (r.tracked()) {
    previous_[0] = previous_[1];
    previous_[1] = {input.timestamp, r.world_from_cam};
    ++tracked_run_;
  } else {
    tracked_run_ = 0;
  }
  const bool new_node =
      restart ||
      (r.tracked() && (last_node_ < 0 || NeedsKeyframe(vo_last_node_, r.world_from_cam, options_.keyframes)));
  if (new_node) {
    NodeMessage m;
    m.id = static_cast<uint32_t>(last_node_ + 1);
    m.features = frame;
    m.vo_world_from_node = r.world_from_cam;
    m.restart = restart;
    odometry_.AddKeyframe(frame, r.world_from_cam);
    last_node_ = static_cast<int>(m.id);
    vo_last_node_ = r.world_from_cam;
    if (options_.threaded) {
      std::lock_guard<std::mutex> lock(mutex_);
      node_queue_.push_back(std::move(m));
      cv_.notify_all();
    } else {
      node_queue_.push_back(std::move(m));
    }
  }
  if (last_node_ >= 0) {
    record.node = last_node_;
    record.node_from_cam = vo_last_node_.inverse() * r.world_from_cam;
    record.odometry_pose = r.world_from_cam;
  }
  record.front_end_ms = timer.ElapsedMs();
  frames_.push_back(std::move(record));
}

bool SlamSystem::AddSvdLink(uint32_t from, uint32_t to) {
  const LinkEstimate e =
      EstimateLink(*nodes_[from].features, *nodes_[to].features, norm_, options_.links, &camera_);
  if (!e.ok) return false;
  PoseGraphLink link;
  link.from = from;
  link.to = to;
  link.from_T_to = e.from_T_to;
  link.information = e.information;
  graph_.AddLink(link);
  return true;
}

void SlamSystem::RunBackEnd(const NodeMessage& node) {
  const Timer timer;
  const uint32_t k = node.id;
  nodes_.push_back(node);
  const FrameFeatures& fk = *node.features;
  // Initial guess: the predecessor's optimised pose composed with the odometry.
  Eigen::Isometry3d guess = node.vo_world_from_node;
  if (k > 0) {
    const NodeMessage& prev = nodes_[k - 1];
    guess = graph_.Pose(k - 1) * (prev.vo_world_from_node.inverse() * node.vo_world_from_node);
  }
  graph_.AddNode(guess);
  std::set<uint32_t> linked;
  if (k > 0) {
    // The predecessor link: the odometry's relative pose, weighted by the SVD
    // fit of the two nodes when it succeeds.
    const NodeMessage& prev = nodes_[k - 1];
    PoseGraphLink link;
    link.from = k - 1;
    link.to = k;
    link.from_T_to = prev.vo_world_from_node.inverse() * node.vo_world_from_node;
    link.sequential = true;
    if (node.restart) {
      link.information = DiagonalInformation(1.0, 45.0);
    } else {
      const LinkEstimate svd = EstimateLink(*prev.features, fk, norm_, options_.links, &camera_);
      link.information = svd.ok ? svd.information
                                : DiagonalInformation(options_.fallback_sigma_m, options_.fallback_sigma_deg);
    }
    graph_.AddLink(link);
    linked.insert(k - 1);
  }
  // SVD links to the nodes before the predecessor.
  for (int w = 2; w <= options_.window_links + 1 && static_cast<int>(k) - w >= 0; ++w) {
    const auto j = static_cast<uint32_t>(static_cast<int>(k) - w);
    linked.insert(j);
    AddSvdLink(j, k);
  }
  // Loop candidates: the repository's, then nodes near in space.
  const Timer repository_timer;
  std::vector<LoopCandidate> candidates = loops_.QueryAndInsert(k, fk.timestamp, fk.descriptors);
  if (loops_.Enabled()) repository_ms_.push_back(repository_timer.ElapsedMs());
  std::vector<uint32_t> tries;
  for (const LoopCandidate& c : candidates) {
    if (linked.count(c.node) == 0) tries.push_back(c.node);
  }
  if (options_.proximity_candidates > 0) {
    std::vector<std::pair<double, uint32_t>> near;
    for (uint32_t j = 0; j < k; ++j) {
      if (linked.count(j) != 0) continue;
      if (fk.timestamp - nodes_[j].features->timestamp < options_.loops.exclude_recent_s) continue;
      if (std::find(tries.begin(), tries.end(), j) != tries.end()) continue;
      const Eigen::Isometry3d rel = graph_.Pose(j).inverse() * guess;
      const double angle = RotationAngleDeg(rel);
      if (rel.translation().norm() > options_.proximity_m || angle > options_.proximity_deg) continue;
      near.emplace_back(angle + 100.0 * rel.translation().norm(), j);
    }
    std::sort(near.begin(), near.end());
    for (size_t i = 0; i < near.size() && static_cast<int>(i) < options_.proximity_candidates; ++i) {
      tries.push_back(near[i].second);
    }
  }
  for (uint32_t j : tries) {
    if (AddSvdLink(j, k)) ++loop_closures_;
  }
  if (k > 0) {
    const PoseGraphSummary s = graph_.Optimize();
    optimise_ms_.push_back(s.solve_ms);
    links_removed_ += s.links_removed;
  }
  back_end_ms_.push_back(timer.ElapsedMs());
}

SlamResult SlamSystem::Finish() {
  LOWVIS_CHECK_ARG(!finished_, "SlamSystem", "a system that is not finished", "finished");
  if (options_.threaded) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return !pending_.has_value() && !front_busy_; });
      stopping_ = true;
      cv_.notify_all();
    }
    front_thread_.join();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      front_done_ = true;
      cv_.notify_all();
    }
    back_thread_.join();
  }
  finished_ = true;
  if (error_) std::rethrow_exception(error_);

  SlamResult result;
  // Frames in time order: processed ones and dropped ones merged.
  result.frames = frames_;
  result.frames.insert(result.frames.end(), dropped_.begin(), dropped_.end());
  std::stable_sort(result.frames.begin(), result.frames.end(), [](const SlamFrame& a, const SlamFrame& b) {
    return a.timestamp < b.timestamp;
  });
  for (const SlamFrame& f : result.frames) {
    if (!f.processed || f.node < 0) continue;
    // Its node: the one it was tracked from, or the next one when that is
    // nearer in time and the odometry ran on without a restart between them
    // (the relative pose then carries less odometry drift).
    auto node = static_cast<uint32_t>(f.node);
    Eigen::Isometry3d node_from_cam = f.node_from_cam;
    if (options_.nearest_node && node + 1 < nodes_.size() && !nodes_[node + 1].restart) {
      const NodeMessage& next = nodes_[node + 1];
      const double t_this = nodes_[node].features->timestamp;
      if (next.features->timestamp - f.timestamp < f.timestamp - t_this) {
        node = node + 1;
        node_from_cam = next.vo_world_from_node.inverse() * f.odometry_pose;
      }
    }
    result.trajectory.push_back({f.timestamp, graph_.Pose(node) * node_from_cam});
    result.odometry.push_back({f.timestamp, f.odometry_pose});
  }
  for (const NodeMessage& n : nodes_) {
    result.keyframes.push_back({n.features->timestamp, graph_.Pose(n.id)});
  }
  result.links = graph_.Links();

  SlamSummary& s = result.summary;
  s.detector = detector_->Name();
  s.descriptor = extractor_->Name();
  s.frames = static_cast<int>(result.frames.size());
  std::vector<double> front_ms, per_kp, extract_ms;
  double share = 0;
  int tracked = 0;
  for (const SlamFrame& f : frames_) {
    front_ms.push_back(f.front_end_ms);
    extract_ms.push_back(f.extract_ms);
    if (f.keypoints > 0) per_kp.push_back(1000.0 * f.extract_ms / f.keypoints);
    if (f.state.status == TrackingStatus::kLost) {
      ++s.lost_frames;
    } else if (f.state.matches > 0) {
      share += static_cast<double>(f.state.inliers) / f.state.matches;
      ++tracked;
    }
  }
  s.processed = static_cast<int>(frames_.size());
  s.dropped = static_cast<int>(dropped_.size());
  s.front_end_ms_median = Percentile(front_ms, 0.5);
  s.front_end_ms_mean = Mean(front_ms);
  s.front_end_ms_p95 = Percentile(front_ms, 0.95);
  s.extract_ms_median = Percentile(extract_ms, 0.5);
  s.back_end_ms_median = Percentile(back_end_ms_, 0.5);
  s.back_end_ms_max = back_end_ms_.empty() ? 0 : *std::max_element(back_end_ms_.begin(), back_end_ms_.end());
  s.optimise_ms_median = Percentile(optimise_ms_, 0.5);
  s.optimise_ms_max = optimise_ms_.empty() ? 0 : *std::max_element(optimise_ms_.begin(), optimise_ms_.end());
  s.nodes = static_cast<int>(graph_.NumNodes());
  s.links = static_cast<int>(graph_.NumActiveLinks());
  s.loop_closures = loop_closures_;
  s.links_removed = links_removed_;
  s.tracking_losses = losses_;
  s.restarts = restarts_;
  s.extract_us_per_keypoint = Percentile(per_kp, 0.5);
  s.vo_inlier_share = tracked > 0 ? share / tracked : 0;
  s.repository_ms = Percentile(repository_ms_, 0.5);
  s.links_per_node = s.nodes > 0 ? static_cast<double>(s.links) / s.nodes : 0;
  return result;
}

}  // namespace lowvis::slam
