// Self-supervised patch mining for descriptor training and patch-level
// evaluation (METHODS §1.9): real images, random homographies and photometric
// changes, keypoints of our ORB detector in every view, and correspondences
// from the known homography. Positives are the same keypoint seen in two
// views; negatives are other keypoints of the same image (hard) or of other
// images.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

struct MiningOptions {
  int views = 3;                 // warped views per image (besides the reference)
  int max_keypoints = 1500;      // ORB keypoints per view
  double min_difficulty = 0.2;   // view difficulty drawn in [min, max] (SequenceOptions scaling)
  double max_difficulty = 1.0;
  // Viewpoint strength of the warps (SequenceOptions units): in-plane
  // rotation, foreshortening |h31|,|h32| * half size, and an affine tilt
  // (compression by t along a random direction, the local effect of an
  // out-of-plane rotation by acos(1/t): t = 2 is 60 degrees), t drawn
  // log-uniformly in [1, max_tilt^difficulty]; max_tilt 1 draws nothing.
  double max_rotation_deg = 30;
  double max_perspective = 0.35;
  double max_tilt = 1.0;
  double max_distance_px = 2.0;  // a view keypoint within this of the projection is the same point
  double max_log_scale = 0.25;   // |log(size ratio / expected ratio)|
  double max_angle_deg = 25;     // orientation vs the homography's prediction
  int max_points_per_image = 800;  // reference keypoints kept (the ones seen in most views first)
  double min_separation_px = 4;  // kept reference keypoints differ by more than this in x or y
  double patch_scale = 1.0;      // patch window = patch_scale * kp.size (ORB: 1.0)
  int threads = 0;               // threads over images
  void Validate() const;
};

// Patches of many views; patch i is rows 32i..32i+31 of `patches`.
struct PatchSet {
  cv::Mat patches;             // CV_8UC1, 32 x 32N
  std::vector<int> image;      // source image index
  std::vector<int> view;       // 0 = reference, 1.. = warped views
  std::vector<int> point;      // physical point id (unique over the set)
  std::vector<std::string> image_names;  // per source image
  int size() const { return static_cast<int>(point.size()); }
  cv::Mat Patch(int i) const { return patches.rowRange(32 * i, 32 * i + 32); }
};

// Lists image files (jpg, jpeg, png, ppm, pgm, bmp, tif) in the given files or
// directories (recursively), sorted by path. IoError for a missing path.
std::vector<std::string> ListImages(const std::vector<std::string>& paths);

// Mines patches from `image_paths` (loaded as gray); deterministic for a seed
// and independent of the thread count.
PatchSet MinePatches(const std::vector<std::string>& image_paths, uint64_t seed,
                     const MiningOptions& options);

// Pair lists: positives (same point, different views), negatives.
struct PatchPairs {
  std::vector<int> a, b;
  std::vector<int8_t> label;  // +1 positive, -1 negative
  int size() const { return static_cast<int>(a.size()); }
};

// `positives` random positive pairs and `negatives` negatives, half of them
// from the same image (hard) and half from other images; deterministic.
PatchPairs SamplePairs(const PatchSet& set, int positives, int negatives, uint64_t seed);

}  // namespace lowvis
