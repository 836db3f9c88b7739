// Synthetic RGB-D sequences in the TUM layout, for SLAM tests on loops and
// room-scale paths that the real data here lacks: a room of textured planes
// (floor, ceiling, four walls) and boxes (desks, cabinets), ray-cast per pixel
// with real photographs as textures (mip-mapped, anisotropic lookups; edges
// supersampled), a Kinect-like depth model, and a camera that follows a real
// TUM trajectory or a generated loop around the room.
//
// Frames: the world is z-up (as the TUM motion-capture frames are); the camera
// looks along +z with x right and y down; poses are world_from_cam. Depth is
// the z coordinate in the camera frame, in metres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lowvis/eval/tum.h"
#include "lowvis/geometry/camera.h"

namespace lowvis {

// An axis-aligned box in the world frame (metres).
struct SceneBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// The geometry of a scene: the camera moves inside `room` (its six faces are
// seen from inside) and `boxes` stand in it (seen from outside).
struct SceneLayout {
  SceneBox room;
  std::vector<SceneBox> boxes;

  // Throws std::invalid_argument unless every box has min < max on each axis
  // (finite) and every box lies inside the room.
  void Validate() const;
};

// How photographs are laid on surfaces.
struct SceneTextureOptions {
  double min_texel_m = 0.002;        // size of one texture pixel on a box face, drawn per face
  double max_texel_m = 0.003;        // in [min_texel_m, max_texel_m] (seen at 0.8-2 m)
  double room_min_texel_m = 0.0032;  // the same for floor, walls and ceiling
  double room_max_texel_m = 0.004;   // (seen at 1.5-4 m); twice that on the ceiling
  double ambient = 0.7;              // shading: ambient + diffuse * cos / (1 + (r / 4 m)^2)
  double diffuse = 0.6;              // from a point light 0.3 m below the ceiling's centre

  void Validate() const;
};

// Photographs for textures, 640x480 BGR. Lists the image files of `paths`
// (files, or directories searched recursively, sorted) and cuts each to its
// most textured 4:3 window (100, 85 or 70 % of the image, at least 440 px
// wide, so enlarged at most 1.45 times). A photograph is kept if that window
// has >= 80 % of its 16x16 blocks textured (grey-level deviation >= 6), a mean
// grey level of 40..225, and is sharp but not noise-like (fine detail / coarse
// detail in [0.3, 1.1]); one per scene (names that differ only in a one- or
// two-digit or single-capital suffix, as aloeL/aloeR, graf1/graf3,
// left01/left02, are views of one scene: the first usable one is kept) and no
// near-duplicates (thumbnail correlation > 0.85). Grey-only images are dropped
// when 16 or more colour ones remain. IoError for a missing path or an
// unreadable image file.
std::vector<cv::Mat> LoadTexturePhotos(const std::vector<std::string>& paths);

// The default texture sources: DataRoot()/yorkurban and
// /usr/share/doc/opencv-doc/examples/data, those of them that exist.
std::vector<std::string> DefaultTextureSources();

// A textured scene, ready to be ray-cast. Immutable after construction, so one
// scene can be rendered from many threads.
class RgbdScene {
 public:
  // `textures`: CV_8UC3 images (at least one), e.g. from LoadTexturePhotos.
  // Texture panels, their placement, texel sizes and tints are drawn from
  // `seed`. Box faces that no point of `viewpoints` (if given) is in front of
  // take no photograph of their own, so more are left for the rest. Throws
  // std::invalid_argument for a bad layout, options or textures.
  RgbdScene(const SceneLayout& layout,
            const std::vector<cv::Mat>& textures,
            uint64_t seed,
            const SceneTextureOptions& options = {},
            const std::vector<Eigen::Vector3d>& viewpoints = {});
  ~RgbdScene();
  RgbdScene(const RgbdScene&) = delete;
  RgbdScene& operator=(const RgbdScene&) = delete;

  const SceneLayout& layout() const;
  // Photograph entries the panels took (a quarter counts as one entry) and
  // the distinct entries there are (2 per photograph: as is and mirrored);
  // entries repeat only when the first exceeds the second.
  int deck_entries_used() const;
  int deck_size() const;
  // The ray parameter t of the first surface hit by origin + t * direction
  // (t > 0, in units of |direction|); +inf if nothing is hit.
  double Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

 private:
  friend class RgbdRenderer;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct RgbdRenderOptions {
  int max_anisotropy = 4;       // texture samples along the long axis of a pixel's footprint
  double lod_bias = -0.5;       // added to the mip level: -0.5 matches a 16-sample box-filtered render
  int edge_supersampling = 2;   // n x n samples on pixels at surface and panel edges (1 = off)
  int motion_blur_samples = 1;  // > 1: average of this many sub-frame renders
  double exposure_s = 0.02;     // time spanned by the motion-blur samples (seconds)

  void Validate() const;
};

// One noise-free render.
struct RenderedRgbd {
  cv::Mat bgr;      // CV_32FC3, 0..255 (not clamped), before exposure gain and noise
  cv::Mat depth_m;  // CV_32FC1, the z of the surface seen through each pixel centre; 0 = nothing
};

// Renders `scene` through `camera` (distortion applied if the camera has it:
// pixel (u, v) shows the undistorted ray of that distorted pixel, so
// camera.BackProject(pixel, depth) is the surface point). Rows run in
// parallel with cv::parallel_for_; the output does not depend on the thread
// count. Thread-safe for concurrent calls.
class RgbdRenderer {
 public:
  RgbdRenderer(const RgbdScene& scene, const PinholeCamera& camera, const RgbdRenderOptions& options = {});
  ~RgbdRenderer();
  RgbdRenderer(const RgbdRenderer&) = delete;
  RgbdRenderer& operator=(const RgbdRenderer&) = delete;

  // A single render at one pose.
  RenderedRgbd Render(const Eigen::Isometry3d& world_from_cam) const;
  // Depth only (as Render's depth_m), about four times faster.
  cv::Mat RenderDepth(const Eigen::Isometry3d& world_from_cam) const;
  // With motion blur: colour averaged over options.motion_blur_samples poses
  // pose_at(s), s evenly spread over [-exposure_s / 2, +exposure_s / 2]; depth
  // from pose_at(0).
  RenderedRgbd RenderBlurred(const std::function<Eigen::Isometry3d(double)>& pose_at) const;

 private:
  struct Impl;
  void RenderInto(const Eigen::Isometry3d& world_from_cam, cv::Mat* bgr, cv::Mat* depth_m) const;
  const RgbdScene& scene_;  // must outlive the renderer
  PinholeCamera camera_;
  RgbdRenderOptions options_;
  std::unique_ptr<Impl> impl_;
};

// The Kinect-like depth model (Khoshelham & Elberink 2012 for the noise law).
struct KinectDepthOptions {
  bool noise = true;              // add N(0, sigma_z^2), sigma_z = a + b (z - z0)^2
  double sigma_a_m = 0.0012;      // a
  double sigma_b_per_m = 0.0019;  // b
  double sigma_z0_m = 0.4;        // z0
  double min_depth_m = 0.4;       // nearer: no depth
  double max_depth_m = 4.0;       // farther: no depth
  double edge_jump = 0.05;        // a 4-neighbour's depth differs by more than this fraction:
                                  // hole (both sides), plus one more pixel into the far side's shadow
  double depth_scale = 5000.0;    // units per metre of the 16-bit output

  void Validate() const;
};

// The 16-bit depth image (CV_16UC1, 0 = no depth) of a true depth map
// (CV_32FC1, metres, 0 = nothing): holes at edges and outside the range, then
// noise, then rounding to the 1/depth_scale grid. Deterministic for `seed`,
// independent of the thread count.
cv::Mat ApplyKinectDepthModel(const cv::Mat& depth_m, const KinectDepthOptions& options, uint64_t seed);

// `trajectory` (sorted, at least 2 poses) re-sampled at `rate_hz` from its first
// stamp, for `seconds` (0 = to its end): positions interpolated linearly,
// rotations by slerp between the neighbouring poses.
Trajectory ResampleTrajectory(const Trajectory& trajectory, double rate_hz, double seconds);

// A generated loop around a room: an ellipse of semi-axes (a, b) around the
// room's centre, gone round once at constant speed, looking outward at the walls
// (turned towards the direction of travel), pitched down, with a small wobble
// of height (5 cm), pitch (3 deg), yaw (4 deg) and roll (1.5 deg), each a whole
// number of periods per lap. The last pose is one frame before the first, so
// the path closes.
struct RoomLoopOptions {
  double semi_axis_x_m = 2.0, semi_axis_y_m = 1.4;  // the ellipse (room: grown by wall_margin_m)
  double speed_mps = 0.4;                           // used when seconds = 0
  double height_m = 1.4;                            // camera height above the floor
  double pitch_down_deg = 15;                       // mean downward pitch
  double outward_deg = 55;                          // view yaw from travel direction
  double wobble = 1;                                // scales the height/pitch/yaw/roll wobble
  double wall_margin_m = 1.7;                       // walls this far beyond the ellipse

  void Validate() const;
};
// The loop at `rate_hz` over `seconds` (0 = perimeter / speed_mps) from
// `start_time`, in a world frame whose floor is z = 0 and whose room is centred
// on x = y = 0.
Trajectory MakeRoomLoopTrajectory(const RoomLoopOptions& options,
                                  double rate_hz,
                                  double seconds,
                                  double start_time);

// A room around a camera path (world z-up): the path's footprint grown by
// `margin_m` (at least 4 m x 4 m), floor at z = 0 when the path is higher than
// 0.6 m (else 1.4 m below it), ceiling >= 2.7 m; a desk where the camera
// circles (the path's centre is clear of it) and one where it mostly looks
// (the median floor point on the optical axes), each with objects on top, and
// cabinets and boxes along the walls; no box comes within `clearance_m` of a
// camera position. Deterministic for `seed`.
SceneLayout MakeRoomAroundTrajectory(const Trajectory& path,
                                     uint64_t seed,
                                     double margin_m = 1.3,
                                     double clearance_m = 0.5,
                                     const Eigen::Vector2d& room_min_size = {4.0, 4.0});

// Everything that makes a sequence.
struct RgbdSequenceOptions {
  Trajectory trajectory;              // camera path to follow (re-sampled); empty with loop_room
  bool loop_room = false;             // generate a loop around the room instead
  RoomLoopOptions loop;               // the loop, when loop_room
  double seconds = 0;                 // length (0: the whole trajectory, or one lap)
  double rate_hz = 30;                // frame rate
  std::vector<std::string> textures;  // texture files/directories; empty = DefaultTextureSources()
  uint64_t seed = 1;                  // scene, noise and jitter seed
  bool motion_blur = false;           // average 5 sub-frame renders over a 20 ms exposure
  bool exposure_jitter = false;       // auto-exposure-like gain changes (0.75..1.3, smooth)
  double rgb_noise_sigma = 1.0;       // grey-level noise added to the 8-bit colour
  bool fr1_distortion = false;        // render through the fr1 distortion (camera.txt says so)
  bool depth_at_depth_stamp = true;   // depth rendered at its own stamp (2-8 ms after the colour,
                                      // as a Kinect's), else at the colour pose
  double room_margin_m = 1.3;         // walls this far beyond the trajectory's footprint
  KinectDepthOptions depth;           // depth model
  RgbdRenderOptions render;           // renderer (motion_blur sets its blur samples)
  SceneTextureOptions texture;        // texturing
  int png_compression = -1;           // -1: EncodeFastPng; 0..9: cv::imwrite at that zlib level
  std::string source_name;            // written into groundtruth.txt's '# file:' header line

  void Validate() const;
};

struct RgbdSequenceSummary {
  std::string dir;
  int frames = 0;
  double seconds = 0;         // time spanned by the frames
  int textures = 0;           // photographs in use
  int deck_entries_used = 0;  // photograph entries taken by panels (see RgbdScene)
  int deck_size = 0;          // distinct entries (repeats when used > size)
  int boxes = 0;              // boxes in the room
  Eigen::Vector3d room_size = Eigen::Vector3d::Zero();
  double valid_depth_fraction = 0;  // mean over frames of the pixels with depth
  double median_depth_m = 0;        // median over frames of each frame's median depth
  double render_ms_per_frame = 0;   // wall time per frame, rendering only
  double total_s = 0;               // wall time of the whole run
  PinholeCamera camera;             // the camera written to camera.txt
};

// Renders and writes a TUM sequence folder: rgb/<stamp>.png (8-bit BGR),
// depth/<stamp>.png (16-bit, 5000 = 1 m, 0 = none), rgb.txt, depth.txt (3 '#'
// header lines each; depth stamps 2-8 ms after the colour ones, each image
// rendered at the pose of its own stamp), groundtruth.txt (the exact pose of
// every image, colour and depth stamps together, sorted) and camera.txt (fx fy cx cy k1 k2 p1 p2 k3 of the
// rendering camera: fr1 intrinsics, zero distortion unless fr1_distortion). The folder is built under a
// temporary name beside `dir` and renamed at the end. An existing `dir` is an IoError unless `force`, and
// even then only an empty folder or a TUM sequence folder (with rgb.txt or depth.txt) is replaced.
// Byte-identical output for the same options.
RgbdSequenceSummary WriteSyntheticRgbdSequence(const std::string& dir,
                                               const RgbdSequenceOptions& options,
                                               bool force);

// PNG bytes of a CV_8UC3 (BGR, written as RGB) or CV_16UC1 image, made for
// speed (about 5x faster than cv::imwrite at level 1, and smaller): per row the
// Sub, Up or Paeth filter with the smallest sum of absolute residuals, then one
// deflate block of literals under dynamic Huffman codes (zlib's
// Z_HUFFMAN_ONLY). Any PNG reader decodes it losslessly.
std::vector<uint8_t> EncodeFastPng(const cv::Mat& image);

// A short room loop for demos and tests: one lap of a 2.6 m x 2.0 m ellipse
// at 0.45 m/s, rendered at 15 Hz (about 240 frames), seed 5, textured with
// the photographs of `textures`.
RgbdSequenceOptions SmallRoomLoopOptions(const std::vector<std::string>& textures);

// The fr1 intrinsics (517.306408 516.469215 318.643040 255.313989, 640x480),
// with the fr1 distortion or none.
PinholeCamera SyntheticFr1Camera(bool with_distortion);

}  // namespace lowvis
