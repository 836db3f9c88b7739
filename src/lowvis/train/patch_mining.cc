#include "lowvis/train/patch_mining.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/file.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/rng.h"
#include "lowvis/eval/sequences.h"
#include "lowvis/eval/synthetic.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/features/learned/hashsift.h"

namespace lowvis {

void MiningOptions::Validate() const {
  LOWVIS_CHECK_ARG(views >= 1 && views <= 20, "views", "1..20", views);
  LOWVIS_CHECK_ARG(max_keypoints >= 10, "max_keypoints", ">= 10", max_keypoints);
  LOWVIS_CHECK_ARG(min_difficulty >= 0 && min_difficulty <= max_difficulty && max_difficulty <= 1,
                   "difficulty", "0 <= min <= max <= 1", max_difficulty);
  LOWVIS_CHECK_ARG(max_rotation_deg >= 0 && max_rotation_deg <= 180, "max_rotation_deg", "0..180", max_rotation_deg);
  LOWVIS_CHECK_ARG(max_perspective >= 0 && max_perspective < 1, "max_perspective", "in [0, 1)", max_perspective);
  LOWVIS_CHECK_ARG(max_tilt >= 1 && max_tilt <= 8, "max_tilt", "1..8", max_tilt);
  LOWVIS_CHECK_ARG(max_distance_px > 0, "max_distance_px", "> 0", max_distance_px);
  LOWVIS_CHECK_ARG(max_log_scale >= 0 && max_log_scale <= 2, "max_log_scale", "0..2", max_log_scale);
  LOWVIS_CHECK_ARG(max_angle_deg >= 0 && max_angle_deg <= 180, "max_angle_deg", "0..180", max_angle_deg);
  LOWVIS_CHECK_ARG(max_points_per_image >= 1, "max_points_per_image", ">= 1", max_points_per_image);
  LOWVIS_CHECK_ARG(patch_scale > 0, "patch_scale", "> 0", patch_scale);
}

std::vector<std::string> ListImages(const std::vector<std::string>& paths) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  for (const std::string& p : paths) {
    if (!fs::exists(p)) throw IoError(p, "no such file or directory");
    if (fs::is_directory(p)) {
      for (const auto& entry : fs::recursive_directory_iterator(p)) {
        if (entry.is_regular_file() && IsImageFileName(entry.path().string())) out.push_back(entry.path().string());
      }
    } else {
      out.push_back(p);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

namespace {

struct ImagePatches {
  cv::Mat patches;
  std::vector<int> view, point;  // point: local id
};

cv::Point2d Apply(const cv::Matx33d& H, cv::Point2d p) {
  const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

ImagePatches MineImage(const cv::Mat& gray, uint64_t seed, const MiningOptions& o) {
  Rng rng(seed);
  const auto detector = CreateKeypointDetector("orb", o.max_keypoints);
  std::vector<cv::KeyPoint> ref_kps;
  detector->Detect(gray, &ref_kps);
  const int n = static_cast<int>(ref_kps.size());
  // match[v][i] = index of the view keypoint of reference keypoint i, or -1.
  std::vector<std::vector<int>> match(static_cast<size_t>(o.views), std::vector<int>(static_cast<size_t>(n), -1));
  std::vector<std::vector<cv::KeyPoint>> view_kps(static_cast<size_t>(o.views));
  std::vector<cv::Mat> views(static_cast<size_t>(o.views));
  SequenceOptions so;
  so.max_rotation_deg = o.max_rotation_deg;
  so.max_perspective = o.max_perspective;
  for (int v = 0; v < o.views; ++v) {
    const double difficulty = rng.Uniform(o.min_difficulty, o.max_difficulty);
    cv::Matx33d H = RandomViewHomography(gray.size(), difficulty, rng, so);
    if (o.max_tilt > 1) {
      // Area-preserving compression by t along direction phi about the image centre.
      const double t = std::exp(rng.Uniform(0, difficulty * std::log(o.max_tilt)));
      const double phi = rng.Uniform(0, CV_PI);
      const double c = std::cos(phi), s = std::sin(phi), a = std::sqrt(t), b = 1.0 / std::sqrt(t);
      const cv::Matx22d A = cv::Matx22d(c, -s, s, c) * cv::Matx22d(b, 0, 0, a) * cv::Matx22d(c, s, -s, c);
      const double cx = 0.5 * (gray.cols - 1), cy = 0.5 * (gray.rows - 1);
      const cv::Matx33d T(A(0, 0), A(0, 1), cx - A(0, 0) * cx - A(0, 1) * cy,
                          A(1, 0), A(1, 1), cy - A(1, 0) * cx - A(1, 1) * cy, 0, 0, 1);
      H = T * H;
    }
    cv::Mat view = WarpImage(gray, H, gray.size());
    RandomPhotometricChange(&view, rng, so);
    views[static_cast<size_t>(v)] = view;
    std::vector<cv::KeyPoint>& kps = view_kps[static_cast<size_t>(v)];
    detector->Detect(view, &kps);
    // Grid of view keypoints for the nearest search.
    const double cell = 8.0;
    std::map<std::pair<int, int>, std::vector<int>> grid;
    for (size_t j = 0; j < kps.size(); ++j) {
      grid[{static_cast<int>(kps[j].pt.x / cell), static_cast<int>(kps[j].pt.y / cell)}].push_back(static_cast<int>(j));
    }
    for (int i = 0; i < n; ++i) {
      const cv::KeyPoint& kp = ref_kps[static_cast<size_t>(i)];
      const cv::Point2d p(kp.pt.x, kp.pt.y);
      const cv::Point2d q = Apply(H, p);
      // Expected scale and angle from the local behaviour of H.
      const double rad = kp.angle * CV_PI / 180.0;
      const cv::Point2d qd = Apply(H, p + 4.0 * cv::Point2d(std::cos(rad), std::sin(rad)));
      const double expected_scale = std::hypot(qd.x - q.x, qd.y - q.y) / 4.0;
      const double expected_angle = std::atan2(qd.y - q.y, qd.x - q.x) * 180.0 / CV_PI;
      int best = -1;
      double best_d = o.max_distance_px;
      const int gx = static_cast<int>(q.x / cell), gy = static_cast<int>(q.y / cell);
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = grid.find({gx + dx, gy + dy});
          if (it == grid.end()) continue;
          for (int j : it->second) {
            const cv::KeyPoint& c = kps[static_cast<size_t>(j)];
            const double d = std::hypot(c.pt.x - q.x, c.pt.y - q.y);
            if (d > best_d) continue;
            if (std::fabs(std::log(c.size / (kp.size * expected_scale))) > o.max_log_scale) continue;
            double da = std::fmod(std::fabs(c.angle - expected_angle), 360.0);
            da = std::min(da, 360.0 - da);
            if (da > o.max_angle_deg) continue;
            best = j;
            best_d = d;
          }
        }
      }
      match[static_cast<size_t>(v)][static_cast<size_t>(i)] = best;
    }
  }
  // Keep the reference keypoints seen in at least one view, most views first
  // (ties: detector order), at most max_points_per_image.
  std::vector<std::pair<int, int>> order;
  for (int i = 0; i < n; ++i) {
    int seen = 0;
    for (int v = 0; v < o.views; ++v) seen += match[static_cast<size_t>(v)][static_cast<size_t>(i)] >= 0;
    if (seen > 0) order.push_back({-seen, i});
  }
  std::stable_sort(order.begin(), order.end(), [](auto a, auto b) { return a.first < b.first; });
  // One keypoint per location: ORB finds the same corner on several pyramid
  // levels; those would be false negatives of each other.
  std::vector<std::pair<int, int>> kept;
  for (const auto& e : order) {
    const cv::Point2f p = ref_kps[static_cast<size_t>(e.second)].pt;
    bool dup = false;
    for (const auto& k : kept) {
      const cv::Point2f q = ref_kps[static_cast<size_t>(k.second)].pt;
      if (std::fabs(p.x - q.x) <= o.min_separation_px && std::fabs(p.y - q.y) <= o.min_separation_px) {
        dup = true;
        break;
      }
    }
    if (!dup) kept.push_back(e);
    if (static_cast<int>(kept.size()) >= o.max_points_per_image) break;
  }
  order.swap(kept);
  std::sort(order.begin(), order.end(), [](auto a, auto b) { return a.second < b.second; });
  ImagePatches out;
  std::vector<cv::Mat> blocks;
  // Reference patches.
  std::vector<cv::KeyPoint> sel;
  for (size_t k = 0; k < order.size(); ++k) {
    sel.push_back(ref_kps[static_cast<size_t>(order[k].second)]);
    out.view.push_back(0);
    out.point.push_back(static_cast<int>(k));
  }
  // One Mat per block (a Mat reused for the next block would keep its buffer
  // when the sizes agree and overwrite the block already stored). A view may
  // match none of the kept points (a strong warp): its block has no rows and
  // is left out (cv::vconcat rejects it).
  auto add_block = [&](const cv::Mat& image, const std::vector<cv::KeyPoint>& kps) {
    cv::Mat p;
    RectifyPatches(image, kps, o.patch_scale, true, 1, &p);
    if (p.rows > 0) blocks.push_back(p);
  };
  add_block(gray, sel);
  for (int v = 0; v < o.views; ++v) {
    std::vector<cv::KeyPoint> vs;
    for (size_t k = 0; k < order.size(); ++k) {
      const int j = match[static_cast<size_t>(v)][static_cast<size_t>(order[k].second)];
      if (j < 0) continue;
      vs.push_back(view_kps[static_cast<size_t>(v)][static_cast<size_t>(j)]);
      out.view.push_back(v + 1);
      out.point.push_back(static_cast<int>(k));
    }
    add_block(views[static_cast<size_t>(v)], vs);
  }
  if (blocks.empty()) {
    out.patches = cv::Mat(0, 32, CV_8UC1);
  } else {
    cv::vconcat(blocks, out.patches);
  }
  return out;
}

}  // namespace

PatchSet MinePatches(const std::vector<std::string>& image_paths, uint64_t seed,
                     const MiningOptions& options) {
  options.Validate();
  LOWVIS_CHECK_ARG(!image_paths.empty(), "images", "at least one image", 0);
  std::vector<ImagePatches> per(image_paths.size());
  ParallelFor(0, static_cast<int>(image_paths.size()), options.threads, [&](int i) {
    const cv::Mat gray = ReadImage(image_paths[static_cast<size_t>(i)], cv::IMREAD_GRAYSCALE);
    per[static_cast<size_t>(i)] = MineImage(gray, seed * 1000003ULL + static_cast<uint64_t>(i), options);
  });
  PatchSet set;
  std::vector<cv::Mat> blocks;
  int point_base = 0;
  for (size_t i = 0; i < per.size(); ++i) {
    set.image_names.push_back(std::filesystem::path(image_paths[i]).stem().string());
    int max_point = -1;
    for (size_t k = 0; k < per[i].point.size(); ++k) {
      set.image.push_back(static_cast<int>(i));
      set.view.push_back(per[i].view[k]);
      set.point.push_back(point_base + per[i].point[k]);
      max_point = std::max(max_point, per[i].point[k]);
    }
    point_base += max_point + 1;
    if (!per[i].patches.empty()) blocks.push_back(per[i].patches);
  }
  if (!blocks.empty()) cv::vconcat(blocks, set.patches);
  else set.patches = cv::Mat(0, 32, CV_8U);
  return set;
}

PatchPairs SamplePairs(const PatchSet& set, int positives, int negatives, uint64_t seed) {
  Rng rng(seed);
  PatchPairs pairs;
  const int n = set.size();
  if (n < 2) return pairs;
  // Patches grouped by point and by image.
  std::map<int, std::vector<int>> by_point;
  std::map<int, std::vector<int>> by_image;
  for (int i = 0; i < n; ++i) {
    by_point[set.point[static_cast<size_t>(i)]].push_back(i);
    by_image[set.image[static_cast<size_t>(i)]].push_back(i);
  }
  std::vector<const std::vector<int>*> groups;
  for (const auto& kv : by_point) {
    if (kv.second.size() >= 2) groups.push_back(&kv.second);
  }
  if (groups.empty()) return pairs;
  for (int k = 0; k < positives; ++k) {
    const std::vector<int>& g = *groups[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(groups.size()) - 1))];
    const int x = rng.UniformInt(0, static_cast<int>(g.size()) - 1);
    int y = rng.UniformInt(0, static_cast<int>(g.size()) - 2);
    if (y >= x) ++y;
    pairs.a.push_back(g[static_cast<size_t>(x)]);
    pairs.b.push_back(g[static_cast<size_t>(y)]);
    pairs.label.push_back(1);
  }
  for (int k = 0; k < negatives; ++k) {
    const int a = rng.UniformInt(0, n - 1);
    int b = -1;
    for (int tries = 0; tries < 20 && b < 0; ++tries) {
      int c;
      if (k % 2 == 0) {
        const std::vector<int>& same = by_image[set.image[static_cast<size_t>(a)]];
        c = same[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(same.size()) - 1))];
      } else {
        c = rng.UniformInt(0, n - 1);
      }
      if (set.point[static_cast<size_t>(c)] != set.point[static_cast<size_t>(a)]) b = c;
    }
    if (b < 0) continue;
    pairs.a.push_back(a);
    pairs.b.push_back(b);
    pairs.label.push_back(-1);
  }
  return pairs;
}

}  // namespace lowvis
