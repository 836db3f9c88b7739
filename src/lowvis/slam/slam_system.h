// The RGB-D graph SLAM of Hartmann, Klüssendorff and Maehle (ECMR 2013, "A
// comparison of feature descriptors for visual SLAM"), with a descriptor that
// can be swapped for any DescriptorExtractor.
//
// Two threads and a queue between them:
//  - the front end (ExtractFrameFeatures, Odometry: EPnP RANSAC against a
//    500 ms window, relocalisation against keyframes when lost) makes a new
//    node after 5 degrees or 0.1 m (NeedsKeyframe) and queues it;
//  - the back end adds each node to the pose graph with a link to its
//    predecessor (the odometry's relative pose; information from the SVD
//    fit of the two nodes' 3-D points), SVD links to the nodes before it,
//    loop links to the candidates of the global feature repository
//    (LoopDetector) and, optionally, to nodes near it in space, verified by
//    3-D-3-D RANSAC (EstimateLink); then optimises the graph (Ceres) and
//    adapts the link covariances (PoseGraph).
// The front end never reads the back end's poses, so both threads compute
// the same result whatever their timing: unthrottled input (Process) gives
// the same trajectory on every run. Every frame's pose is its node's
// optimised pose composed with its odometry pose relative to that node (the
// node nearest in time, see SlamOptions::nearest_node).
//
// Thread contract: Process / TrySubmit / Finish from one caller thread.
#pragma once

#include <Eigen/Geometry>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/geometry/camera.h"
#include "lowvis/geometry/stamped_pose.h"
#include "lowvis/slam/keyframe_policy.h"
#include "lowvis/slam/link_estimator.h"
#include "lowvis/slam/loop_detector.h"
#include "lowvis/slam/odometry.h"
#include "lowvis/slam/pose_graph.h"
#include "lowvis/slam/rgbd_frame.h"

namespace lowvis::slam {

struct SlamOptions {
  std::string descriptor = "orb";  // any DescriptorExtractorNames() name
  // Any KeypointDetectorNames() name; "" = the descriptor's own detector
  // (DefaultDetectorFor), with "orb" replaced by its SLAM grid variant "orb-grid".
  std::string detector;
  int max_features = 1000;  // keypoints per frame (>= 1)
  DepthOptions depth;
  OdometryOptions odometry;
  KeyframePolicyOptions keyframes;
  LinkEstimatorOptions links;
  LoopDetectorOptions loops;
  PoseGraphOptions graph;
  int window_links = 2;  // SVD links from a new node to the nodes before its predecessor (>= 0)
  // Proximity candidates (as RTAB-Map's RGBD/ProximityBySpace): up to this
  // many nodes within proximity_m and proximity_deg of the new node's
  // current estimate, outside the odometry window, are tried besides the
  // repository's candidates (0 = off, the paper's appearance-only loops).
  int proximity_candidates = 3;
  double proximity_m = 0.5;
  double proximity_deg = 30;
  // Standard deviations of the predecessor link when the SVD fit of the two
  // nodes fails (the odometry's relative pose is still used).
  double fallback_sigma_m = 0.02;
  double fallback_sigma_deg = 1.0;
  // Compensate the delay between depth and image with the odometry's
  // velocity (see ExtractFrameFeatures) when the frame gives a depth time.
  // Off by default: on the 9 fr1/desk frames it raises the frame-to-frame
  // error (3.3 -> 3.7 mm RPE); on fr1/rpy it halves the front end's own drift
  // but worsens the SLAM result (BENCHMARKS.md).
  bool compensate_depth_delay = false;
  int max_lost_frames = 15;  // consecutive lost frames before tracking restarts (>= 1)
  // The result's frame poses use the node nearest in time (the next node
  // when it is nearer than the one the frame was tracked from); false: the
  // node it was tracked from, as the online estimate.
  bool nearest_node = true;
  bool threaded = true;  // false: front and back end run inside Process (tests, profiling)
  void Validate() const;
};

// One input frame's outcome.
struct SlamFrame {
  double timestamp = 0;
  bool processed = false;  // false: dropped (arrived while the front end was busy)
  int node = -1;           // its reference node (-1: no pose, before the first node)
  Eigen::Isometry3d node_from_cam = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d odometry_pose = Eigen::Isometry3d::Identity();  // the front end's own pose
  TrackingState state;
  int keypoints = 0;
  double extract_ms = 0;    // detection + description
  double front_end_ms = 0;  // everything the front end did for the frame
};

struct SlamSummary {
  int frames = 0, processed = 0, dropped = 0;
  int nodes = 0, links = 0, loop_closures = 0, links_removed = 0;
  int tracking_losses = 0;  // episodes of consecutive lost frames
  int lost_frames = 0;
  int restarts = 0;
  double front_end_ms_median = 0, front_end_ms_mean = 0, front_end_ms_p95 = 0;
  double extract_ms_median = 0;  // the detection + description part of the front end
  double back_end_ms_median = 0, back_end_ms_max = 0;
  double optimise_ms_median = 0, optimise_ms_max = 0;
  // The paper's Table I columns.
  double extract_us_per_keypoint = 0;  // median over processed frames
  double vo_inlier_share = 0;          // RANSAC inliers / matches, mean over tracked frames
  double repository_ms = 0;            // median repository query + insert per node
  double links_per_node = 0;           // active links / nodes
  std::string detector, descriptor;
};

struct SlamResult {
  Trajectory trajectory;  // every frame with a pose, by time (TUM: evo and the TUM tools read it)
  Trajectory keyframes;   // the nodes' optimised poses
  Trajectory odometry;    // the front end's poses of the same frames (before any optimisation)
  std::vector<SlamFrame> frames;
  std::vector<LinkState> links;
  SlamSummary summary;
};

class SlamSystem {
 public:
  // std::invalid_argument for bad options, an unknown descriptor/detector or
  // a bad camera.
  SlamSystem(const SlamOptions& options, const PinholeCamera& camera);
  ~SlamSystem();
  SlamSystem(const SlamSystem&) = delete;
  SlamSystem& operator=(const SlamSystem&) = delete;

  // Hands a frame to the front end, waiting while it is busy (no frame is
  // dropped). Timestamps must increase.
  void Process(RgbdFrame frame);
  // Hands a frame over only if the front end is idle; false: dropped.
  bool TrySubmit(RgbdFrame frame);
  // Waits until the front end has finished every frame handed over and
  // returns the front-end time of the last one (ms). For players that
  // simulate real time with a virtual clock.
  double WaitForFrontEnd();
  // Records a frame a player dropped without handing it over.
  void RecordDropped(double timestamp);
  // Waits for both threads to finish their queues, joins them and returns
  // the result. The system takes no frames afterwards.
  SlamResult Finish();

  const SlamOptions& options() const { return options_; }

 private:
  struct NodeMessage {
    uint32_t id = 0;
    std::shared_ptr<const FrameFeatures> features;
    Eigen::Isometry3d vo_world_from_node;
    bool restart = false;  // tracking restarted: the predecessor link is a guess
  };

  // Runs one unit of a thread's work, keeps its first exception for Finish,
  // then clears *busy under the lock and wakes the waiters.
  void RunAndClearBusy(const std::function<void()>& work, bool* busy);
  void FrontEndLoop();
  void BackEndLoop();
  void RunFrontEnd(const RgbdFrame& frame);
  void RunBackEnd(const NodeMessage& node);
  // Estimates the SVD link between two nodes already in nodes_ and adds it
  // to the graph when it is found (back-end thread).
  bool AddSvdLink(uint32_t from, uint32_t to);

  SlamOptions options_;
  PinholeCamera camera_;
  std::unique_ptr<KeypointDetector> detector_;
  std::unique_ptr<DescriptorExtractor> extractor_;
  int norm_ = 0;

  // Front-end state (front-end thread only).
  Odometry odometry_;
  std::vector<SlamFrame> frames_;
  Eigen::Isometry3d vo_last_node_ = Eigen::Isometry3d::Identity();
  int last_node_ = -1;
  // The last two tracked odometry poses, for the velocity (front end).
  StampedPose previous_[2];
  int tracked_run_ = 0;
  int lost_run_ = 0;
  int losses_ = 0;
  int restarts_ = 0;

  // Back-end state (back-end thread only).
  PoseGraph graph_;
  LoopDetector loops_;
  std::vector<NodeMessage> nodes_;
  std::vector<double> back_end_ms_, optimise_ms_, repository_ms_;
  int loop_closures_ = 0;
  int links_removed_ = 0;

  // The hand-over between the caller, the front end and the back end.
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<RgbdFrame> pending_;
  bool front_busy_ = false;
  std::deque<NodeMessage> node_queue_;
  bool back_busy_ = false;
  bool stopping_ = false;
  bool front_done_ = false;
  bool finished_ = false;
  std::vector<SlamFrame> dropped_;  // frames TrySubmit dropped (caller thread)
  std::exception_ptr error_;        // the first exception of either thread
  std::thread front_thread_, back_thread_;
};

}  // namespace lowvis::slam
