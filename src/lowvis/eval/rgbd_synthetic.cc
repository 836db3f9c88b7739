#include "lowvis/eval/rgbd_synthetic.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <numeric>
#include <queue>
#include <sstream>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/file.h"
#include "lowvis/core/image.h"
#include "lowvis/core/rng.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/data.h"

namespace lowvis {
namespace {
namespace fs = std::filesystem;

constexpr int kTexW = 640;
constexpr int kTexH = 480;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// floor() without a library call (SSE2 has no rounding instruction).
inline int FloorToInt(double x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<double>(i) ? 1 : 0);
}

// 1 / d per component, zero components replaced by +1e-300 (so that slab
// tests stay finite; Trace takes the signs from the inverse).
inline Eigen::Vector3d SafeInverse(const Eigen::Vector3d& d) {
  return {1.0 / (d.x() != 0 ? d.x() : 1e-300),
          1.0 / (d.y() != 0 ? d.y() : 1e-300),
          1.0 / (d.z() != 0 ? d.z() : 1e-300)};
}

// log2 to about 0.005 for x > 0 (exponent bits plus a quadratic in the
// mantissa); enough to choose a mip level.
inline float FastLog2(float x) {
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  const float exponent = static_cast<float>(static_cast<int>((bits >> 23) & 0xFF) - 127);
  bits = (bits & 0x007FFFFFu) | 0x3F800000u;
  float m;
  std::memcpy(&m, &bits, sizeof(m));  // in [1, 2)
  return exponent + (-0.34484843f * m + 2.02466578f) * m - 0.67487759f;
}

// ---------------------------------------------------------------------------
// Random numbers: a counter-based stream, so that each row of each frame has
// its own generator and the output does not depend on the thread schedule.

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

uint64_t HashCombine(uint64_t a, uint64_t b) { return SplitMix64(a ^ SplitMix64(b + 0x632BE59BD9B4E019ULL)); }

// The standard normal quantile (Acklam's rational approximation, relative
// error below 1.2e-9), for 0 < p < 1.
double NormalQuantile(double p) {
  static const double a[] = {-3.969683028665376e+01,
                             2.209460984245205e+02,
                             -2.759285104469687e+02,
                             1.383577518672690e+02,
                             -3.066479806614716e+01,
                             2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01,
                             1.615858368580409e+02,
                             -1.556989798598866e+02,
                             6.680131188771972e+01,
                             -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03,
                             -3.223964580411365e-01,
                             -2.400758277161838e+00,
                             -2.549732539343734e+00,
                             4.374664141464968e+00,
                             2.938163982698783e+00};
  static const double d[] = {
      7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00};
  const double low = 0.02425;
  if (p < low) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - low) return -NormalQuantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// The normal quantile at the centres of 2^16 equal-probability cells: a draw
// is one table read (the tails are cut at 4.3 sigma; the variance is within
// 0.02 % of 1).
const std::vector<float>& NormalTable() {
  static const std::vector<float> table = [] {
    constexpr int kSize = 1 << 16;
    std::vector<float> t(kSize);
    for (int i = 0; i < kSize; ++i)
      t[static_cast<size_t>(i)] = static_cast<float>(NormalQuantile((i + 0.5) / kSize));
    return t;
  }();
  return table;
}

class StreamRng {
 public:
  explicit StreamRng(uint64_t seed) : state_(SplitMix64(seed)), table_(NormalTable().data()) {}
  uint64_t Next() {
    state_ += 0x9E3779B97F4A7C15ULL;
    uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Standard normal: four draws per 64-bit number.
  float Normal() {
    if (left_ == 0) {
      bits_ = Next();
      left_ = 4;
    }
    --left_;
    const float value = table_[bits_ & 0xFFFF];
    bits_ >>= 16;
    return value;
  }

 private:
  uint64_t state_;
  const float* table_;
  uint64_t bits_ = 0;
  int left_ = 0;
};

// ---------------------------------------------------------------------------
// Textures.

// One mip level, BGRx (4 bytes per texel, so that a texel is one vector).
struct MipLevel {
  const uint8_t* data = nullptr;
  int width = 0, height = 0;
  size_t step = 0;
  float max_x = 0, max_y = 0;
};

struct MipTexture {
  std::vector<cv::Mat> storage;  // CV_8UC4; level 0 is kTexW x kTexH
  std::vector<MipLevel> levels;
};

MipTexture BuildMip(const cv::Mat& bgr) {
  MipTexture t;
  cv::Mat level;
  cv::cvtColor(bgr, level, cv::COLOR_BGR2BGRA);
  t.storage.push_back(level);
  while (std::min(t.storage.back().cols, t.storage.back().rows) > 4) {
    cv::Mat down;
    cv::pyrDown(t.storage.back(), down);
    t.storage.push_back(down);
  }
  for (const cv::Mat& m : t.storage) {
    MipLevel l;
    l.data = m.data;
    l.width = m.cols;
    l.height = m.rows;
    l.step = m.step[0];
    l.max_x = static_cast<float>(m.cols - 1);
    l.max_y = static_cast<float>(m.rows - 1);
    t.levels.push_back(l);
  }
  return t;
}

// Accumulates weight * bilinear(level, x, y) into acc[0..3] (16-byte aligned); texel centres at
// integer coordinates, clamped to the image.
inline void AddBilinear(const MipLevel& m, float x, float y, float w, float* acc) {
  x = std::min(std::max(x, 0.f), m.max_x);
  y = std::min(std::max(y, 0.f), m.max_y);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const size_t dx = x0 < m.width - 1 ? 4 : 0;
  const size_t dy = y0 < m.height - 1 ? m.step : 0;
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const uint8_t* p = m.data + static_cast<size_t>(y0) * m.step + 4 * static_cast<size_t>(x0);
  const float w00 = (1 - fx) * (1 - fy) * w, w01 = fx * (1 - fy) * w, w10 = (1 - fx) * fy * w,
              w11 = fx * fy * w;
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  auto texel = [&](const uint8_t* q) {
    int32_t bits;
    std::memcpy(&bits, q, 4);
    return _mm_cvtepi32_ps(_mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(bits), zero), zero));
  };
  __m128 sum = _mm_mul_ps(texel(p), _mm_set1_ps(w00));
  sum = _mm_add_ps(sum, _mm_mul_ps(texel(p + dx), _mm_set1_ps(w01)));
  sum = _mm_add_ps(sum, _mm_mul_ps(texel(p + dy), _mm_set1_ps(w10)));
  sum = _mm_add_ps(sum, _mm_mul_ps(texel(p + dy + dx), _mm_set1_ps(w11)));
  _mm_store_ps(acc, _mm_add_ps(_mm_load_ps(acc), sum));
#else
  for (size_t c = 0; c < 4; ++c) {
    acc[c] += w00 * p[c] + w01 * p[dx + c] + w10 * p[dy + c] + w11 * p[dy + dx + c];
  }
#endif
}

// Trilinear lookup at level-0 coordinates (u, v) in [0, W) x [0, H).
inline void AddTrilinear(const MipTexture& t, float u, float v, float lod, float w, float* acc) {
  const int last = static_cast<int>(t.levels.size()) - 1;
  int level = static_cast<int>(lod);
  float frac = lod - static_cast<float>(level);
  if (level >= last) {
    level = last;
    frac = 0;
  }
  const float s = 1.f / static_cast<float>(1 << level);
  AddBilinear(t.levels[static_cast<size_t>(level)], u * s - 0.5f, v * s - 0.5f, w * (1 - frac), acc);
  if (frac > 0) {
    AddBilinear(
        t.levels[static_cast<size_t>(level + 1)], u * s * 0.5f - 0.5f, v * s * 0.5f - 0.5f, w * frac, acc);
  }
}

cv::Mat CropResize43(const cv::Mat& image) {
  int w = image.cols, h = image.rows;
  if (w * 3 > h * 4) {
    w = h * 4 / 3;
  } else {
    h = w * 3 / 4;
  }
  const cv::Rect roi((image.cols - w) / 2, (image.rows - h) / 2, w, h);
  cv::Mat out;
  cv::resize(image(roi), out, cv::Size(kTexW, kTexH), 0, 0, w >= kTexW ? cv::INTER_AREA : cv::INTER_CUBIC);
  return out;
}

// 1 where a 16x16 block of `gray` has a grey-level deviation of at least 6.
cv::Mat TexturedBlocks(const cv::Mat& gray) {
  cv::Mat map(gray.rows / 16, gray.cols / 16, CV_32F);
  for (int y = 0; y < map.rows; ++y) {
    for (int x = 0; x < map.cols; ++x) {
      cv::Scalar mean, stddev;
      cv::meanStdDev(gray(cv::Rect(16 * x, 16 * y, 16, 16)), mean, stddev);
      map.at<float>(y, x) = stddev[0] >= 6.0 ? 1.f : 0.f;
    }
  }
  return map;
}

// Fine detail (below a 1-pixel blur) over coarser detail (1 to 4 pixels):
// about 0.3-1.0 for photographs, above 1.1 for noise and dense synthetic
// patterns.
double FineToCoarse(const cv::Mat& gray) {
  cv::Mat f, b1, b4;
  gray.convertTo(f, CV_32F);
  cv::GaussianBlur(f, b1, cv::Size(0, 0), 1.0);
  cv::GaussianBlur(f, b4, cv::Size(0, 0), 4.0);
  cv::Scalar m1, s1, m2, s2;
  cv::meanStdDev(f - b1, m1, s1);
  cv::meanStdDev(b1 - b4, m2, s2);
  return s1[0] / std::max(s2[0], 1e-6);
}

// Narrowest accepted window of a photograph, in its own pixels: resized to
// kTexW, it is enlarged at most 4/3 times.
constexpr double kMinCropWidth = 440;

// The 4:3 window of `image` (full size, or 85 % or 70 % of it, at 5 x 5
// positions, at least kMinCropWidth wide) with the largest share of textured
// blocks, resized to kTexW x kTexH; *textured gets that share. Empty if the
// image is too small.
cv::Mat MostTexturedCrop(const cv::Mat& image, double* textured) {
  const double scale = 640.0 / image.cols;
  cv::Mat small, gray;
  cv::resize(image,
             small,
             cv::Size(640, std::max(16, static_cast<int>(std::lround(image.rows * scale)))),
             0,
             0,
             scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::cvtColor(small, gray, cv::COLOR_BGR2GRAY);
  const cv::Mat blocks = TexturedBlocks(gray);
  cv::Mat integral;
  cv::integral(blocks, integral, CV_64F);
  const int full_w = std::min(blocks.cols, blocks.rows * 4 / 3), full_h = full_w * 3 / 4;
  double best = -1;
  cv::Rect best_rect;
  for (const double f : {1.0, 0.85, 0.7}) {
    const int w = std::max(4, static_cast<int>(full_w * f)), h = std::max(3, static_cast<int>(full_h * f));
    if (w > blocks.cols || h > blocks.rows) continue;
    if (w * 16 / scale < kMinCropWidth) continue;  // would be enlarged too much
    for (int iy = 0; iy < 5; ++iy) {
      for (int ix = 0; ix < 5; ++ix) {
        const int x = (blocks.cols - w) * ix / 4, y = (blocks.rows - h) * iy / 4;
        const double sum = integral.at<double>(y + h, x + w) - integral.at<double>(y, x + w) -
                           integral.at<double>(y + h, x) + integral.at<double>(y, x);
        const double share = sum / (w * h);
        if (share > best + 1e-9) {  // ties keep the larger, earlier window
          best = share;
          best_rect = cv::Rect(x, y, w, h);
        }
      }
    }
  }
  *textured = std::max(best, 0.0);
  if (best < 0) return cv::Mat();
  // Back to the original image's pixels.
  const double to_orig = 16.0 / scale;
  cv::Rect roi(static_cast<int>(best_rect.x * to_orig),
               static_cast<int>(best_rect.y * to_orig),
               static_cast<int>(best_rect.width * to_orig),
               static_cast<int>(best_rect.height * to_orig));
  roi &= cv::Rect(0, 0, image.cols, image.rows);
  if (roi.width < 16 || roi.height < 12) roi = cv::Rect(0, 0, image.cols, image.rows);
  return CropResize43(image(roi));
}

cv::Mat Thumbnail(const cv::Mat& gray) {
  cv::Mat small;
  cv::resize(gray, small, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  small.convertTo(small, CV_64F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(small, mean, stddev);
  small = (small - mean[0]) / std::max(stddev[0], 1e-6) / std::sqrt(static_cast<double>(small.total()));
  return small;
}

bool IsGrey(const cv::Mat& bgr) {
  cv::Mat channels[3];
  cv::split(bgr, channels);
  return cv::norm(channels[0], channels[1], cv::NORM_L1) + cv::norm(channels[1], channels[2], cv::NORM_L1) <
         2.0 * static_cast<double>(bgr.total());
}

// The folder and the file stem without a suffix of one or two digits or of a
// single capital after a lower-case letter ("graf1", "left01", "aloeL",
// "leuvenA" -> "graf", "left", "aloe", "leuven"; "P1020177" stays).
std::string SceneKey(const std::string& path) {
  const fs::path p(path);
  std::string stem = p.stem().string();
  size_t digits = 0;
  while (digits < stem.size() && std::isdigit(static_cast<unsigned char>(stem[stem.size() - 1 - digits])))
    ++digits;
  if (digits >= 1 && digits <= 2 && stem.size() - digits >= 3 &&
      std::isalpha(static_cast<unsigned char>(stem[stem.size() - 1 - digits]))) {
    stem.resize(stem.size() - digits);
  } else if (digits == 0 && stem.size() >= 4 && std::isupper(static_cast<unsigned char>(stem.back())) &&
             std::islower(static_cast<unsigned char>(stem[stem.size() - 2]))) {
    stem.pop_back();
  }
  return (p.parent_path() / stem).string();
}

std::vector<std::string> ListImageFiles(const std::vector<std::string>& paths) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) {
      files.push_back(p);
      continue;
    }
    if (!fs::is_directory(p, ec)) throw IoError(p, "no such texture file or directory");
    std::vector<std::string> found;
    for (auto it = fs::recursive_directory_iterator(p, fs::directory_options::skip_permission_denied, ec);
         !ec && it != fs::recursive_directory_iterator();
         it.increment(ec)) {
      if (it->is_regular_file(ec) && IsImageFileName(it->path().string()))
        found.push_back(it->path().string());
    }
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  return files;
}

// ---------------------------------------------------------------------------
// Trajectories.

Eigen::Isometry3d MakePose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  pose.translation() = t;
  return pose;
}

// The pose at time `t`, interpolated between the neighbouring poses (clamped
// at the ends).
Eigen::Isometry3d InterpolatePose(const Trajectory& traj, double t) {
  if (t <= traj.front().timestamp) return traj.front().world_from_cam;
  if (t >= traj.back().timestamp) return traj.back().world_from_cam;
  const auto it = std::upper_bound(
      traj.begin(), traj.end(), t, [](double v, const StampedPose& p) { return v < p.timestamp; });
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  const double span = b.timestamp - a.timestamp;
  const double f = span > 0 ? (t - a.timestamp) / span : 0.0;
  const Eigen::Quaterniond qa(a.world_from_cam.linear()), qb(b.world_from_cam.linear());
  const Eigen::Vector3d p = (1 - f) * a.world_from_cam.translation() + f * b.world_from_cam.translation();
  return MakePose(qa.slerp(f, qb), p);
}

void CheckTrajectory(const Trajectory& traj) {
  LOWVIS_CHECK_ARG(traj.size() >= 2, "trajectory", "at least 2 poses", traj.size());
  for (size_t i = 0; i < traj.size(); ++i) {
    LOWVIS_CHECK_ARG(std::isfinite(traj[i].timestamp), "trajectory", "finite timestamps", traj[i].timestamp);
    LOWVIS_CHECK_ARG(traj[i].world_from_cam.matrix().allFinite(), "trajectory", "finite poses", i);
    if (i > 0) {
      LOWVIS_CHECK_ARG(traj[i].timestamp >= traj[i - 1].timestamp,
                       "trajectory",
                       "timestamps sorted in increasing order",
                       "a decrease at pose " + std::to_string(i));
    }
  }
  LOWVIS_CHECK_ARG(traj.back().timestamp > traj.front().timestamp,
                   "trajectory",
                   "a positive time span",
                   traj.back().timestamp - traj.front().timestamp);
}

// The loop: an ellipse gone round once in `duration` seconds; every wobble
// has a whole number of periods per lap, so pose(duration) == pose(0).
class RoomLoop {
 public:
  RoomLoop(const RoomLoopOptions& o, double duration) : o_(o), duration_(duration) {
    constexpr int kSteps = 4096;
    arc_.resize(kSteps + 1);
    arc_[0] = 0;
    for (int i = 1; i <= kSteps; ++i) {
      arc_[static_cast<size_t>(i)] = arc_[static_cast<size_t>(i - 1)] +
                                     (Point(2 * kPi * i / kSteps) - Point(2 * kPi * (i - 1) / kSteps)).norm();
    }
  }
  double perimeter() const { return arc_.back(); }

  // t in seconds from the start of the lap.
  Eigen::Isometry3d Pose(double t) const {
    const double phase = t / duration_;  // laps
    const double s = std::fmod(phase, 1.0) * perimeter();
    const auto it = std::lower_bound(arc_.begin(), arc_.end(), s);
    const size_t i = std::min<size_t>(std::max<ptrdiff_t>(it - arc_.begin(), 1), arc_.size() - 1);
    const double f = (s - arc_[i - 1]) / std::max(arc_[i] - arc_[i - 1], 1e-12);
    const double theta = 2 * kPi * (static_cast<double>(i - 1) + f) / static_cast<double>(arc_.size() - 1);
    const double a = o_.semi_axis_x_m, b = o_.semi_axis_y_m;
    const Eigen::Vector2d tangent = Eigen::Vector2d(-a * std::sin(theta), b * std::cos(theta)).normalized();
    const Eigen::Vector2d outward = Eigen::Vector2d(b * std::cos(theta), a * std::sin(theta)).normalized();
    const double w = o_.wobble, deg = kPi / 180;
    const double two_pi_phase = 2 * kPi * phase;
    const double yaw = (o_.outward_deg + w * 4.0 * std::sin(9 * two_pi_phase)) * deg;
    const double pitch = (o_.pitch_down_deg + w * 3.0 * std::sin(7 * two_pi_phase + 1.0)) * deg;
    const double roll = w * 1.5 * deg * std::sin(5 * two_pi_phase + 2.0);
    const double height = o_.height_m + w * 0.05 * std::sin(6 * two_pi_phase + 0.5);
    const Eigen::Vector2d dir = std::cos(yaw) * tangent + std::sin(yaw) * outward;
    const Eigen::Vector3d forward(std::cos(pitch) * dir.x(), std::cos(pitch) * dir.y(), -std::sin(pitch));
    const Eigen::Vector3d right0 = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d down0 = forward.cross(right0);
    const Eigen::Vector3d right = std::cos(roll) * right0 + std::sin(roll) * down0;
    const Eigen::Vector3d down = forward.cross(right);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear().col(0) = right;
    pose.linear().col(1) = down;
    pose.linear().col(2) = forward;
    const Eigen::Vector2d p = Point(theta);
    pose.translation() = Eigen::Vector3d(p.x(), p.y(), height);
    return pose;
  }

 private:
  Eigen::Vector2d Point(double theta) const {
    return {o_.semi_axis_x_m * std::cos(theta), o_.semi_axis_y_m * std::sin(theta)};
  }
  RoomLoopOptions o_;
  double duration_;
  std::vector<double> arc_;  // cumulative arc length at theta = 2 pi i / steps
};

double LoopDuration(const RoomLoopOptions& o, double seconds) {
  if (seconds > 0) return seconds;
  return RoomLoop(o, 1.0).perimeter() / o.speed_mps;
}

// ---------------------------------------------------------------------------
// Layout helpers.

double PointBoxDistance(const Eigen::Vector3d& p, const SceneBox& b) {
  const Eigen::Vector3d d = (b.min - p).cwiseMax(p - b.max).cwiseMax(Eigen::Vector3d::Zero());
  return d.norm();
}

bool BoxesOverlap(const SceneBox& a, const SceneBox& b, double gap) {
  for (int k = 0; k < 3; ++k) {
    if (a.max[k] + gap <= b.min[k] || b.max[k] + gap <= a.min[k]) return false;
  }
  return true;
}

SceneBox MakeBox(double x0, double y0, double z0, double x1, double y1, double z1) {
  SceneBox b;
  b.min = Eigen::Vector3d(std::min(x0, x1), std::min(y0, y1), std::min(z0, z1));
  b.max = Eigen::Vector3d(std::max(x0, x1), std::max(y0, y1), std::max(z0, z1));
  return b;
}

}  // namespace

// ---------------------------------------------------------------------------
// Options.

void SceneLayout::Validate() const {
  auto check_box = [](const SceneBox& b, const std::string& name) {
    LOWVIS_CHECK_ARG(b.min.allFinite() && b.max.allFinite(), name, "finite corners", "a non-finite value");
    for (int k = 0; k < 3; ++k) {
      LOWVIS_CHECK_ARG(b.min[k] < b.max[k], name, "min < max on every axis", "axis " + std::to_string(k));
    }
  };
  check_box(room, "layout.room");
  for (size_t i = 0; i < boxes.size(); ++i) {
    const std::string name = "layout.boxes[" + std::to_string(i) + "]";
    check_box(boxes[i], name);
    for (int k = 0; k < 3; ++k) {
      LOWVIS_CHECK_ARG(boxes[i].min[k] >= room.min[k] - 1e-9 && boxes[i].max[k] <= room.max[k] + 1e-9,
                       name,
                       "a box inside the room",
                       "one outside it on axis " + std::to_string(k));
    }
  }
}

void SceneTextureOptions::Validate() const {
  LOWVIS_CHECK_ARG(std::isfinite(min_texel_m) && min_texel_m > 0, "min_texel_m", "> 0", min_texel_m);
  LOWVIS_CHECK_ARG(std::isfinite(max_texel_m) && max_texel_m >= min_texel_m,
                   "max_texel_m",
                   ">= min_texel_m (" + std::to_string(min_texel_m) + ")",
                   max_texel_m);
  LOWVIS_CHECK_ARG(
      std::isfinite(room_min_texel_m) && room_min_texel_m > 0, "room_min_texel_m", "> 0", room_min_texel_m);
  LOWVIS_CHECK_ARG(std::isfinite(room_max_texel_m) && room_max_texel_m >= room_min_texel_m,
                   "room_max_texel_m",
                   ">= room_min_texel_m (" + std::to_string(room_min_texel_m) + ")",
                   room_max_texel_m);
  LOWVIS_CHECK_ARG(std::isfinite(ambient) && ambient >= 0, "ambient", ">= 0", ambient);
  LOWVIS_CHECK_ARG(std::isfinite(diffuse) && diffuse >= 0, "diffuse", ">= 0", diffuse);
}

void RgbdRenderOptions::Validate() const {
  LOWVIS_CHECK_ARG(
      max_anisotropy >= 1 && max_anisotropy <= 16, "max_anisotropy", "in [1, 16]", max_anisotropy);
  LOWVIS_CHECK_ARG(edge_supersampling >= 1 && edge_supersampling <= 8,
                   "edge_supersampling",
                   "in [1, 8]",
                   edge_supersampling);
  LOWVIS_CHECK_ARG(
      std::isfinite(lod_bias) && lod_bias >= -2 && lod_bias <= 2, "lod_bias", "in [-2, 2]", lod_bias);
  LOWVIS_CHECK_ARG(motion_blur_samples >= 1 && motion_blur_samples <= 64,
                   "motion_blur_samples",
                   "in [1, 64]",
                   motion_blur_samples);
  LOWVIS_CHECK_ARG(std::isfinite(exposure_s) && exposure_s >= 0 && exposure_s <= 1,
                   "exposure_s",
                   "in [0, 1] seconds",
                   exposure_s);
}

void KinectDepthOptions::Validate() const {
  LOWVIS_CHECK_ARG(std::isfinite(sigma_a_m) && sigma_a_m >= 0, "sigma_a_m", ">= 0", sigma_a_m);
  LOWVIS_CHECK_ARG(
      std::isfinite(sigma_b_per_m) && sigma_b_per_m >= 0, "sigma_b_per_m", ">= 0", sigma_b_per_m);
  LOWVIS_CHECK_ARG(std::isfinite(sigma_z0_m), "sigma_z0_m", "a finite value", sigma_z0_m);
  LOWVIS_CHECK_ARG(std::isfinite(min_depth_m) && min_depth_m >= 0, "min_depth_m", ">= 0", min_depth_m);
  LOWVIS_CHECK_ARG(std::isfinite(max_depth_m) && max_depth_m > min_depth_m,
                   "max_depth_m",
                   "> min_depth_m (" + std::to_string(min_depth_m) + ")",
                   max_depth_m);
  LOWVIS_CHECK_ARG(std::isfinite(edge_jump) && edge_jump > 0, "edge_jump", "> 0", edge_jump);
  LOWVIS_CHECK_ARG(std::isfinite(depth_scale) && depth_scale > 0 && max_depth_m * depth_scale < 65535.0,
                   "depth_scale",
                   "> 0 with max_depth_m * depth_scale < 65535",
                   depth_scale);
}

void RoomLoopOptions::Validate() const {
  LOWVIS_CHECK_ARG(
      std::isfinite(semi_axis_x_m) && semi_axis_x_m > 0, "loop.semi_axis_x_m", "> 0", semi_axis_x_m);
  LOWVIS_CHECK_ARG(
      std::isfinite(semi_axis_y_m) && semi_axis_y_m > 0, "loop.semi_axis_y_m", "> 0", semi_axis_y_m);
  LOWVIS_CHECK_ARG(std::isfinite(speed_mps) && speed_mps > 0, "loop.speed_mps", "> 0", speed_mps);
  LOWVIS_CHECK_ARG(std::isfinite(height_m) && height_m > 0.5 && height_m < 2.3,
                   "loop.height_m",
                   "in (0.5, 2.3) m",
                   height_m);
  LOWVIS_CHECK_ARG(std::isfinite(pitch_down_deg) && std::abs(pitch_down_deg) <= 60,
                   "loop.pitch_down_deg",
                   "in [-60, 60]",
                   pitch_down_deg);
  LOWVIS_CHECK_ARG(std::isfinite(outward_deg) && std::abs(outward_deg) <= 180,
                   "loop.outward_deg",
                   "in [-180, 180]",
                   outward_deg);
  LOWVIS_CHECK_ARG(std::isfinite(wobble) && wobble >= 0 && wobble <= 5, "loop.wobble", "in [0, 5]", wobble);
  LOWVIS_CHECK_ARG(
      std::isfinite(wall_margin_m) && wall_margin_m >= 0.8, "loop.wall_margin_m", ">= 0.8 m", wall_margin_m);
}

void RgbdSequenceOptions::Validate() const {
  LOWVIS_CHECK_ARG(loop_room != !trajectory.empty(),
                   "trajectory / loop_room",
                   "exactly one of a trajectory and loop_room",
                   loop_room ? "both" : "neither");
  if (!loop_room) CheckTrajectory(trajectory);
  if (loop_room) loop.Validate();
  LOWVIS_CHECK_ARG(
      std::isfinite(seconds) && seconds >= 0 && seconds <= 36000, "seconds", "in [0, 36000]", seconds);
  LOWVIS_CHECK_ARG(
      std::isfinite(rate_hz) && rate_hz >= 0.1 && rate_hz <= 1000, "rate_hz", "in [0.1, 1000]", rate_hz);
  if (loop_room && seconds > 0) {
    const double speed = RoomLoop(loop, 1.0).perimeter() / seconds;
    LOWVIS_CHECK_ARG(speed <= 2.0,
                     "seconds",
                     "a lap of at most 2 m/s (at least " +
                         std::to_string(RoomLoop(loop, 1.0).perimeter() / 2.0) + " s for this loop)",
                     seconds);
  }
  LOWVIS_CHECK_ARG(std::isfinite(rgb_noise_sigma) && rgb_noise_sigma >= 0 && rgb_noise_sigma <= 50,
                   "rgb_noise_sigma",
                   "in [0, 50]",
                   rgb_noise_sigma);
  LOWVIS_CHECK_ARG(
      std::isfinite(room_margin_m) && room_margin_m >= 0.8, "room_margin_m", ">= 0.8 m", room_margin_m);
  LOWVIS_CHECK_ARG(
      png_compression >= -1 && png_compression <= 9, "png_compression", "in [-1, 9]", png_compression);
  depth.Validate();
  render.Validate();
  texture.Validate();
}

PinholeCamera SyntheticFr1Camera(bool with_distortion) {
  PinholeCamera c;
  c.fx = 517.306408;
  c.fy = 516.469215;
  c.cx = 318.643040;
  c.cy = 255.313989;
  c.width = 640;
  c.height = 480;
  if (with_distortion) c.distortion = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};
  return c;
}

// ---------------------------------------------------------------------------
// Texture photographs.

std::vector<std::string> DefaultTextureSources() {
  std::vector<std::string> dirs;
  std::error_code ec;
  const std::string york = (fs::path(DataRoot()) / "yorkurban").string();
  if (fs::is_directory(york, ec)) dirs.push_back(york);
  const std::string doc = "/usr/share/doc/opencv-doc/examples/data";
  if (fs::is_directory(doc, ec)) dirs.push_back(doc);
  return dirs;
}

std::vector<cv::Mat> LoadTexturePhotos(const std::vector<std::string>& paths) {
  const std::vector<std::string> files = ListImageFiles(paths);
  std::vector<cv::Mat> resized(files.size()), thumbs(files.size());
  std::vector<std::string> errors(files.size());
  std::vector<uint8_t> keep(files.size(), 0), grey(files.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(files.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const size_t k = static_cast<size_t>(i);
      const cv::Mat image = cv::imread(files[k], cv::IMREAD_COLOR);
      if (image.empty()) {
        errors[k] = "cannot read image";
        continue;
      }
      if (std::min(image.cols * 3, image.rows * 4) < kMinCropWidth * 3) continue;  // no 480x360 window
      cv::Mat whole;
      cv::cvtColor(CropResize43(image), whole, cv::COLOR_BGR2GRAY);
      thumbs[k] = Thumbnail(whole);
      double textured = 0;
      resized[k] = MostTexturedCrop(image, &textured);
      if (resized[k].empty()) continue;
      cv::Mat gray;
      cv::cvtColor(resized[k], gray, cv::COLOR_BGR2GRAY);
      const double mean = cv::mean(gray)[0];
      const double fine = FineToCoarse(gray);
      keep[k] = textured >= 0.8 && fine >= 0.3 && fine <= 1.1 && mean >= 40 && mean <= 225 ? 1 : 0;
      grey[k] = IsGrey(resized[k]) ? 1 : 0;
    }
  });
  for (size_t k = 0; k < files.size(); ++k) {
    if (!errors[k].empty()) throw IoError(files[k], errors[k]);
  }
  // One image per scene: names that differ only in a short suffix are
  // views of one scene (stereo pairs, exposure and viewpoint series), and
  // near-identical images are judged on their thumbnails.
  std::vector<size_t> kept;
  std::vector<std::string> scenes;
  for (size_t k = 0; k < files.size(); ++k) {
    if (!keep[k]) continue;
    const std::string scene = SceneKey(files[k]);
    if (std::find(scenes.begin(), scenes.end(), scene) != scenes.end()) continue;
    bool duplicate = false;
    for (const size_t j : kept) duplicate = duplicate || thumbs[k].dot(thumbs[j]) > 0.85;
    if (duplicate) continue;
    kept.push_back(k);
    scenes.push_back(scene);
  }
  size_t colour = 0;
  for (const size_t k : kept) colour += grey[k] ? 0 : 1;
  std::vector<cv::Mat> out;
  for (const size_t k : kept) {
    if (grey[k] && colour >= 16) continue;  // grey ones only when colour ones are few
    out.push_back(resized[k]);
  }
  return out;
}

// ---------------------------------------------------------------------------
// The scene.

namespace {

// One textured rectangle: part of the plane x[axis] = plane, seen from the
// side of `normal`.
struct Surface {
  int axis = 0;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  int ua = 0, va = 1;     // world axes of texture u and v
  double us = 1, vs = 1;  // their signs
  double u0 = 0, v0 = 0;  // texel offsets of the panel grid
  double inv_texel = 1 / 0.003;
  float normal_sign = 1;  // normal = normal_sign * e_axis
  float tint[3] = {1, 1, 1};
  int ci0 = 0, cj0 = 0, cols = 1, rows = 1;        // panel index ranges
  std::vector<int> panel_texture;                  // per panel (rows x cols): 2 * texture + mirrored
  std::vector<std::array<float, 2>> panel_offset;  // per panel: texel offset of its piece
};

}  // namespace

struct RgbdScene::Impl {
  SceneLayout layout;
  SceneTextureOptions options;
  std::vector<MipTexture> textures;
  std::vector<Surface> surfaces;  // 6 room faces, then 6 per box
  Eigen::Vector3d light = Eigen::Vector3d::Zero();
  float ambient_f = 0, diffuse_f = 0;
  int deck_used = 0, deck_size = 0;

  // The nearest surface along o + t d; surface -1 if none.
  // Only the boxes listed in `boxes` (count `box_count`) are tested, in
  // that order; `box_near[i]`, if given, is a lower bound of the distance
  // from o to boxes[i], non-decreasing in i, so that the search stops at the
  // first box that cannot be nearer than the best hit. `inv_d` is 1 / d with
  // zero components of d replaced by a tiny value.
  inline double Trace(const Eigen::Vector3d& o,
                      const Eigen::Vector3d& d,
                      const Eigen::Vector3d& inv_d,
                      const int* boxes,
                      const float* box_near,
                      int box_count,
                      int* surface) const {
    const SceneBox& room = layout.room;
    const double ox = o.x(), oy = o.y(), oz = o.z();
    const double ix = inv_d.x(), iy = inv_d.y(), iz = inv_d.z();
    // Leaving the room: the nearest of the three faces ahead.
    const double tx = ((ix > 0 ? room.max.x() : room.min.x()) - ox) * ix;
    const double ty = ((iy > 0 ? room.max.y() : room.min.y()) - oy) * iy;
    const double tz = ((iz > 0 ? room.max.z() : room.min.z()) - oz) * iz;
    double best = tx;
    int surf = ix > 0 ? 1 : 0;
    if (ty < best) {
      best = ty;
      surf = iy > 0 ? 3 : 2;
    }
    if (tz < best) {
      best = tz;
      surf = iz > 0 ? 5 : 4;
    }
    if (!(best > 0)) surf = -1;  // outside the room
    // Boxes: slab tests.
    int hit = -1;
    const double inv_len = box_near != nullptr ? 1.0 / d.norm() : 0.0;
    for (int i = 0; i < box_count; ++i) {
      if (box_near != nullptr && box_near[i] * inv_len >= best) break;
      const SceneBox& box = layout.boxes[static_cast<size_t>(boxes[i])];
      const double x1 = (box.min.x() - ox) * ix, x2 = (box.max.x() - ox) * ix;
      const double y1 = (box.min.y() - oy) * iy, y2 = (box.max.y() - oy) * iy;
      const double z1 = (box.min.z() - oz) * iz, z2 = (box.max.z() - oz) * iz;
      const double t_near = std::max(std::max(std::min(x1, x2), std::min(y1, y2)), std::min(z1, z2));
      const double t_far = std::min(std::min(std::max(x1, x2), std::max(y1, y2)), std::max(z1, z2));
      if (t_near <= t_far && t_near > 0 && t_near < best) {
        best = t_near;
        hit = boxes[i];
      }
    }
    if (hit >= 0) {
      const SceneBox& box = layout.boxes[static_cast<size_t>(hit)];
      const double nx = std::min((box.min.x() - ox) * ix, (box.max.x() - ox) * ix);
      const double ny = std::min((box.min.y() - oy) * iy, (box.max.y() - oy) * iy);
      const double nz = std::min((box.min.z() - oz) * iz, (box.max.z() - oz) * iz);
      int entry = 0;
      if (ny > nx) entry = 1;
      if (nz > std::max(nx, ny)) entry = 2;
      surf = 6 + 6 * hit + 2 * entry + (inv_d[entry] < 0 ? 1 : 0);
    }
    *surface = surf;
    return best;
  }

  // Shaded colour (0..255 scale) of surface `s` at P with the footprint of
  // one sample given by dP/dx and dP/dy; returns the panel index.
  inline int Shade(int s,
                   const Eigen::Vector3d& P,
                   const Eigen::Vector3d& dpdx,
                   const Eigen::Vector3d& dpdy,
                   int max_aniso,
                   float lod_bias,
                   float* rgb) const {
    const Surface& sf = surfaces[static_cast<size_t>(s)];
    const double u = sf.us * P[sf.ua] * sf.inv_texel - sf.u0;
    const double v = sf.vs * P[sf.va] * sf.inv_texel - sf.v0;
    const int ci = std::min(std::max(FloorToInt(u * (1.0 / kTexW)) - sf.ci0, 0), sf.cols - 1);
    const int cj = std::min(std::max(FloorToInt(v * (1.0 / kTexH)) - sf.cj0, 0), sf.rows - 1);
    const int panel = cj * sf.cols + ci;
    const std::array<float, 2>& offset = sf.panel_offset[static_cast<size_t>(panel)];
    float lu = static_cast<float>(u - static_cast<double>(ci + sf.ci0) * kTexW) + offset[0];
    const float lv = static_cast<float>(v - static_cast<double>(cj + sf.cj0) * kTexH) + offset[1];
    const float su = static_cast<float>(sf.us * sf.inv_texel), sv = static_cast<float>(sf.vs * sf.inv_texel);
    const float ax = su * static_cast<float>(dpdx[sf.ua]), ay = sv * static_cast<float>(dpdx[sf.va]);
    const float bx = su * static_cast<float>(dpdy[sf.ua]), by = sv * static_cast<float>(dpdy[sf.va]);
    const float la2 = ax * ax + ay * ay, lb2 = bx * bx + by * by;
    float mx = ax, my = ay, lmaj2 = la2, lmin2 = lb2;
    if (lb2 > la2) {
      mx = bx;
      my = by;
      lmaj2 = lb2;
      lmin2 = la2;
    }
    // Samples along the long axis of the footprint, each filtered at the
    // footprint's short side (at most max_aniso of them).
    int n = 1;
    if (max_aniso > 1 && lmaj2 > 1.f) {
      const float ratio = std::sqrt(lmaj2 / std::max(lmin2, 1e-12f));
      n = std::min(static_cast<int>(ratio + 0.99f), max_aniso);
      n = std::max(n, 1);
    }
    const float footprint2 = lmaj2 / static_cast<float>(n * n);
    const float lod = footprint2 > 1.f ? std::max(0.5f * FastLog2(footprint2) + lod_bias, 0.f) : 0.f;
    const int entry = sf.panel_texture[static_cast<size_t>(panel)];
    const MipTexture& tex = textures[static_cast<size_t>(entry >> 1)];
    if (entry & 1) {  // mirrored
      lu = kTexW - lu;
      mx = -mx;
    }
    alignas(16) float acc[4] = {0, 0, 0, 0};
    if (n == 1) {
      AddTrilinear(tex, lu, lv, lod, 1.f, acc);
    } else {
      const float w = 1.f / static_cast<float>(n);
      for (int i = 0; i < n; ++i) {
        const float off = (static_cast<float>(i) + 0.5f) * w - 0.5f;
        AddTrilinear(tex, lu + off * mx, lv + off * my, lod, w, acc);
      }
    }
    const float lx = static_cast<float>(light.x() - P.x()), ly = static_cast<float>(light.y() - P.y()),
                lz = static_cast<float>(light.z() - P.z());
    const float r2 = lx * lx + ly * ly + lz * lz;
    const float along = sf.axis == 0 ? lx : (sf.axis == 1 ? ly : lz);
    const float cosine = std::max(0.f, sf.normal_sign * along / std::sqrt(r2));
    const float shade = ambient_f + diffuse_f * cosine / (1.f + r2 * (1.f / 16.f));
    for (int c = 0; c < 3; ++c) rgb[c] = acc[c] * shade * sf.tint[c];
    return panel;
  }
};

RgbdScene::RgbdScene(const SceneLayout& layout,
                     const std::vector<cv::Mat>& textures,
                     uint64_t seed,
                     const SceneTextureOptions& options,
                     const std::vector<Eigen::Vector3d>& viewpoints)
    : impl_(std::make_unique<Impl>()) {
  layout.Validate();
  options.Validate();
  LOWVIS_CHECK_ARG(!textures.empty(), "textures", "at least one image", 0);
  Impl& s = *impl_;
  s.layout = layout;
  s.options = options;
  s.ambient_f = static_cast<float>(options.ambient);
  s.diffuse_f = static_cast<float>(options.diffuse);
  std::vector<int> colour, grey;
  s.textures.reserve(textures.size());
  for (size_t i = 0; i < textures.size(); ++i) {
    const cv::Mat& t = textures[i];
    LOWVIS_CHECK_ARG(!t.empty() && (t.type() == CV_8UC3 || t.type() == CV_8UC1),
                     "textures[" + std::to_string(i) + "]",
                     "a CV_8UC3 or CV_8UC1 image",
                     t.empty() ? std::string("an empty image") : TypeName(t.type()));
    cv::Mat bgr = t;
    if (t.type() == CV_8UC1) cv::cvtColor(t, bgr, cv::COLOR_GRAY2BGR);
    if (bgr.cols != kTexW || bgr.rows != kTexH) bgr = CropResize43(bgr);
    (IsGrey(bgr) ? grey : colour).push_back(static_cast<int>(i));
    s.textures.push_back(BuildMip(bgr));
  }
  Rng rng(seed);
  // The deck: colour photographs, then their mirror images (which
  // rotation-invariant descriptors do not match to the originals), then the
  // grey ones likewise, each group in a seeded order. Panels take entries in
  // turn (value = 2 * texture + mirrored), so nothing repeats before the deck
  // is used up; faces smaller than a quarter photograph take quarters.
  std::vector<int> deck;
  for (const std::vector<int>* group : {&colour, &grey}) {
    for (int mirrored = 0; mirrored < 2; ++mirrored) {
      std::vector<int> order = *group;
      std::shuffle(order.begin(), order.end(), rng.engine());
      for (int t : order) deck.push_back(2 * t + mirrored);
    }
  }
  size_t next_entry = 0;
  auto take_entry = [&]() { return deck[next_entry++ % deck.size()]; };
  // Open entries cut into gx x gy pieces (640/gx x 480/gy texels), with the
  // number of pieces still free, one per way of cutting.
  struct Cut {
    int gx = 1, gy = 1;
    int entry = 0;
    int left = 0;
  };
  std::vector<Cut> cuts = {{4, 4}, {4, 2}, {2, 4}, {2, 2}, {2, 1}, {1, 2}, {1, 1}};
  std::stable_sort(
      cuts.begin(), cuts.end(), [](const Cut& a, const Cut& b) { return a.gx * a.gy > b.gx * b.gy; });

  const SceneBox& room = layout.room;
  s.light = Eigen::Vector3d(
      0.5 * (room.min.x() + room.max.x()), 0.5 * (room.min.y() + room.max.y()), room.max.z() - 0.3);
  // The faces: room faces 2k (the min side, seen from +k) and 2k+1, then six
  // per box (2k the min side, seen from -k).
  std::vector<SceneBox> extents;
  auto add_surface =
      [&](int axis, bool positive_normal, const SceneBox& extent, double brightness, bool is_room) {
        Surface sf;
        sf.axis = axis;
        sf.normal = Eigen::Vector3d::Zero();
        sf.normal[axis] = positive_normal ? 1 : -1;
        sf.normal_sign = positive_normal ? 1.f : -1.f;
        if (axis == 2) {
          sf.ua = 0;
          sf.va = 1;
          sf.us = 1;
          sf.vs = -1;
        } else {
          sf.ua = axis == 0 ? 1 : 0;
          sf.va = 2;
          sf.vs = -1;  // image rows run downwards
          const Eigen::Vector3d right = (-sf.normal).cross(Eigen::Vector3d::UnitZ());
          sf.us = right[sf.ua] >= 0 ? 1 : -1;  // photographs read left to right from the front
        }
        sf.inv_texel = is_room ? 1.0 / rng.Uniform(options.room_min_texel_m, options.room_max_texel_m + 1e-12)
                               : 1.0 / rng.Uniform(options.min_texel_m, options.max_texel_m + 1e-12);
        sf.u0 = rng.Uniform(0, kTexW);
        sf.v0 = rng.Uniform(0, kTexH);
        const double b = brightness * rng.Uniform(0.88, 1.12);
        for (float& c : sf.tint) c = static_cast<float>(b * rng.Uniform(0.95, 1.05));
        s.surfaces.push_back(std::move(sf));
        extents.push_back(extent);
      };
  for (int k = 0; k < 3; ++k) {
    for (int side = 0; side < 2; ++side) {
      const double brightness = k < 2 ? 1.0 : (side == 0 ? 0.85 : 1.0);  // floor a bit darker
      add_surface(k, side == 0, room, brightness, true);
      // The ceiling, seldom seen and only from afar, with texels twice as
      // large (so it takes a quarter of the photographs).
      if (k == 2 && side == 1) s.surfaces.back().inv_texel *= 0.5;
    }
  }
  for (const SceneBox& box : layout.boxes) {
    for (int k = 0; k < 3; ++k) {
      for (int side = 0; side < 2; ++side) add_surface(k, side == 1, box, 1.0, false);
    }
  }
  // Panels, in order of how much a face is seen: floor and walls, box
  // faces, the ceiling; faces that cannot be seen (box bottoms, backs against
  // a wall) take no photograph of their own.
  // A box face is hidden if it lies on a wall or the floor, or if no
  // viewpoint is in front of its plane.
  auto priority = [&](size_t i) {
    if (i < 6) return i == 5 ? 2 : 0;
    const Surface& sf = s.surfaces[i];
    const SceneBox& e = extents[i];
    const double plane = sf.normal_sign > 0 ? e.max[sf.axis] : e.min[sf.axis];
    const double wall = sf.normal_sign > 0 ? room.max[sf.axis] : room.min[sf.axis];
    if (std::abs(plane - wall) < 0.01) return 3;
    if (sf.axis == 2 && sf.normal_sign < 0) return 3;
    if (viewpoints.empty()) return 1;
    for (const Eigen::Vector3d& c : viewpoints) {
      if (sf.normal_sign * (c[sf.axis] - plane) > 0) return 1;
    }
    return 3;
  };
  std::vector<size_t> order(s.surfaces.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return priority(a) < priority(b); });
  for (const size_t i : order) {
    Surface& sf = s.surfaces[i];
    const SceneBox& e = extents[i];
    const double ua_lo = sf.us > 0 ? e.min[sf.ua] : -e.max[sf.ua];
    const double ua_hi = sf.us > 0 ? e.max[sf.ua] : -e.min[sf.ua];
    const double va_lo = sf.vs > 0 ? e.min[sf.va] : -e.max[sf.va];
    const double va_hi = sf.vs > 0 ? e.max[sf.va] : -e.min[sf.va];
    const double w = (ua_hi - ua_lo) * sf.inv_texel, h = (va_hi - va_lo) * sf.inv_texel;
    // A grid of panels from the face's corner; each panel takes the smallest
    // piece of a photograph that holds its visible part, at a random place
    // inside the piece.
    sf.u0 = ua_lo * sf.inv_texel;
    sf.v0 = va_lo * sf.inv_texel;
    sf.ci0 = sf.cj0 = 0;
    sf.cols = std::max(1, static_cast<int>(std::ceil(w / kTexW - 1e-9)));
    sf.rows = std::max(1, static_cast<int>(std::ceil(h / kTexH - 1e-9)));
    sf.panel_texture.assign(static_cast<size_t>(sf.cols * sf.rows), deck.front());
    sf.panel_offset.assign(static_cast<size_t>(sf.cols * sf.rows), {0.f, 0.f});
    if (priority(i) == 3) continue;
    for (int cj = 0; cj < sf.rows; ++cj) {
      for (int ci = 0; ci < sf.cols; ++ci) {
        const double cw = std::min<double>(kTexW, w - ci * kTexW),
                     ch = std::min<double>(kTexH, h - cj * kTexH);
        // The smallest piece that holds the panel (the whole photograph at
        // worst).
        Cut* cut = &cuts.back();
        for (Cut& c : cuts) {
          if (cw < static_cast<double>(kTexW / c.gx) - 1 && ch < static_cast<double>(kTexH / c.gy) - 1) {
            cut = &c;
            break;
          }
        }
        if (cut->left == 0) {
          cut->entry = take_entry();
          cut->left = cut->gx * cut->gy;
        }
        const int piece = --cut->left;
        const int entry = cut->entry;
        const double pw = kTexW / cut->gx, ph = kTexH / cut->gy;
        const double x0 = (piece % cut->gx) * pw, y0 = (piece / cut->gx) * ph;
        const size_t panel = static_cast<size_t>(cj * sf.cols + ci);
        sf.panel_texture[panel] = entry;
        sf.panel_offset[panel] = {static_cast<float>(x0 + rng.Uniform(0, std::max(pw - cw, 0.0) + 1e-9)),
                                  static_cast<float>(y0 + rng.Uniform(0, std::max(ph - ch, 0.0) + 1e-9))};
      }
    }
  }
  s.deck_used = static_cast<int>(next_entry);

  s.deck_size = static_cast<int>(deck.size());
}

RgbdScene::~RgbdScene() = default;

const SceneLayout& RgbdScene::layout() const { return impl_->layout; }
int RgbdScene::deck_entries_used() const { return impl_->deck_used; }
int RgbdScene::deck_size() const { return impl_->deck_size; }

double RgbdScene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
  const Eigen::Vector3d inv = SafeInverse(direction);
  std::vector<int> all(impl_->layout.boxes.size());
  std::iota(all.begin(), all.end(), 0);
  int surface = -1;
  const double t =
      impl_->Trace(origin, direction, inv, all.data(), nullptr, static_cast<int>(all.size()), &surface);
  return surface >= 0 ? t : kInf;
}

// ---------------------------------------------------------------------------
// The renderer.

struct RgbdRenderer::Impl {
  static constexpr int kTile = 16;
  int width = 0, height = 0;
  int tiles_x = 0, tiles_y = 0;
  // Per pixel: the undistorted ray (x, y, 1) and its derivatives per pixel
  // step in u (dx) and v (dy), as 6 floats: x y dxx dxy dyx dyy.
  std::vector<float> rays;
  // Per tile: the bounds of its rays' (x, y), grown by one pixel step.
  std::vector<std::array<double, 4>> tile_bounds;  // x_min x_max y_min y_max
};

namespace {

// Undistorted normalised coordinates of a distorted pixel (Newton on the
// forward model).
Eigen::Vector2d UndistortPixel(const PinholeCamera& c, double u, double v) {
  const Eigen::Vector2d target((u - c.cx) / c.fx, (v - c.cy) / c.fy);
  auto distort = [&](const Eigen::Vector2d& p) {
    const double k1 = c.distortion[0], k2 = c.distortion[1], p1 = c.distortion[2], p2 = c.distortion[3],
                 k3 = c.distortion[4];
    const double x = p.x(), y = p.y(), r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    return Eigen::Vector2d(x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                           y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y);
  };
  Eigen::Vector2d p = target;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d f = distort(p) - target;
    if (f.norm() < 1e-14) break;
    constexpr double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distort(p + Eigen::Vector2d(h, 0)) - distort(p - Eigen::Vector2d(h, 0))) / (2 * h);
    J.col(1) = (distort(p + Eigen::Vector2d(0, h)) - distort(p - Eigen::Vector2d(0, h))) / (2 * h);
    p -= J.inverse() * f;
  }
  return p;
}

}  // namespace

RgbdRenderer::RgbdRenderer(const RgbdScene& scene,
                           const PinholeCamera& camera,
                           const RgbdRenderOptions& options)
    : scene_(scene), camera_(camera), options_(options), impl_(std::make_unique<Impl>()) {
  camera.Validate();
  options.Validate();
  LOWVIS_CHECK_ARG(camera.width <= 8192 && camera.height <= 8192,
                   "camera size",
                   "at most 8192 x 8192",
                   std::to_string(camera.width) + "x" + std::to_string(camera.height));
  Impl& r = *impl_;
  r.width = camera.width;
  r.height = camera.height;
  const size_t w = static_cast<size_t>(r.width), h = static_cast<size_t>(r.height);
  std::vector<Eigen::Vector2d> xy(w * h);
  cv::parallel_for_(cv::Range(0, r.height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      for (int u = 0; u < r.width; ++u) {
        xy[static_cast<size_t>(v) * w + static_cast<size_t>(u)] =
            camera.HasDistortion()
                ? UndistortPixel(camera, u, v)
                : Eigen::Vector2d((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy);
      }
    }
  });
  r.rays.assign(w * h * 6, 0.f);
  for (size_t v = 0; v < h; ++v) {
    for (size_t u = 0; u < w; ++u) {
      const size_t i = v * w + u;
      Eigen::Vector2d dx(1 / camera.fx, 0), dy(0, 1 / camera.fy);
      if (camera.HasDistortion()) {
        const size_t ul = u > 0 ? i - 1 : i, ur = u + 1 < w ? i + 1 : i;
        const size_t vu = v > 0 ? i - w : i, vd = v + 1 < h ? i + w : i;
        if (ur > ul) dx = (xy[ur] - xy[ul]) / static_cast<double>(ur - ul);
        if (vd > vu) dy = (xy[vd] - xy[vu]) / static_cast<double>((vd - vu) / w);
      }
      float* p = &r.rays[i * 6];
      p[0] = static_cast<float>(xy[i].x());
      p[1] = static_cast<float>(xy[i].y());
      p[2] = static_cast<float>(dx.x());
      p[3] = static_cast<float>(dx.y());
      p[4] = static_cast<float>(dy.x());
      p[5] = static_cast<float>(dy.y());
    }
  }
  r.tiles_x = (r.width + Impl::kTile - 1) / Impl::kTile;
  r.tiles_y = (r.height + Impl::kTile - 1) / Impl::kTile;
  r.tile_bounds.assign(static_cast<size_t>(r.tiles_x * r.tiles_y), {kInf, -kInf, kInf, -kInf});
  for (int v = 0; v < r.height; ++v) {
    for (int u = 0; u < r.width; ++u) {
      const float* p = &r.rays[(static_cast<size_t>(v) * w + static_cast<size_t>(u)) * 6];
      const double px = std::abs(p[2]) + std::abs(p[4]), py = std::abs(p[3]) + std::abs(p[5]);
      auto& b = r.tile_bounds[static_cast<size_t>((v / Impl::kTile) * r.tiles_x + u / Impl::kTile)];
      b[0] = std::min(b[0], p[0] - px);
      b[1] = std::max(b[1], p[0] + px);
      b[2] = std::min(b[2], p[1] - py);
      b[3] = std::max(b[3], p[1] + py);
    }
  }
}

RgbdRenderer::~RgbdRenderer() = default;

void RgbdRenderer::RenderInto(const Eigen::Isometry3d& world_from_cam, cv::Mat* bgr, cv::Mat* depth_m) const {
  LOWVIS_CHECK_ARG(
      world_from_cam.matrix().allFinite(), "world_from_cam", "a finite pose", "a non-finite value");
  const RgbdScene::Impl& scene = *scene_.impl_;
  const Impl& r = *impl_;
  const int width = r.width, height = r.height;
  const bool colour = bgr != nullptr;  // else depth only
  if (colour) bgr->create(height, width, CV_32FC3);
  depth_m->create(height, width, CV_32FC1);
  cv::Mat ids(colour ? height : 0, width, CV_32SC1);
  const Eigen::Matrix3d R = world_from_cam.linear();
  const Eigen::Vector3d o = world_from_cam.translation();
  const int max_aniso = options_.max_anisotropy;
  const float lod_bias = static_cast<float>(options_.lod_bias);

  // Boxes per tile: those whose image (in normalised coordinates) overlaps
  // the tile's rays. A box reaching behind the camera plane may be anywhere.
  // Lists run nearest box first, with lower bounds of their distances.
  const int box_count = static_cast<int>(scene.layout.boxes.size());
  const size_t tiles = r.tile_bounds.size();
  const size_t stride = static_cast<size_t>(std::max(box_count, 1));
  std::vector<int> tile_boxes(tiles * stride);
  std::vector<float> tile_near(tiles * stride);
  std::vector<int> tile_counts(tiles, 0);
  {
    const Eigen::Isometry3d cam_from_world = world_from_cam.inverse();
    std::vector<std::array<double, 4>> rects;
    std::vector<int> ids_in_view;
    std::vector<float> near_in_view;
    std::vector<std::pair<double, int>> order;
    for (int b = 0; b < box_count; ++b) {
      order.emplace_back(PointBoxDistance(o, scene.layout.boxes[static_cast<size_t>(b)]), b);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [distance, b] : order) {
      const SceneBox& box = scene.layout.boxes[static_cast<size_t>(b)];
      std::array<double, 4> rect = {kInf, -kInf, kInf, -kInf};
      double z_min = kInf, z_max = -kInf;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner((c & 1) ? box.max.x() : box.min.x(),
                                     (c & 2) ? box.max.y() : box.min.y(),
                                     (c & 4) ? box.max.z() : box.min.z());
        const Eigen::Vector3d p = cam_from_world * corner;
        z_min = std::min(z_min, p.z());
        z_max = std::max(z_max, p.z());
        if (p.z() > 1e-6) {
          rect[0] = std::min(rect[0], p.x() / p.z());
          rect[1] = std::max(rect[1], p.x() / p.z());
          rect[2] = std::min(rect[2], p.y() / p.z());
          rect[3] = std::max(rect[3], p.y() / p.z());
        }
      }
      if (z_max <= 1e-6) continue;  // wholly behind the camera
      if (z_min <= 1e-6) rect = {-kInf, kInf, -kInf, kInf};
      rects.push_back(rect);
      ids_in_view.push_back(b);
      // Rounded down to float, and made a little smaller, so that it stays a
      // lower bound.
      near_in_view.push_back(static_cast<float>(distance * (1 - 1e-6)));
    }
    for (size_t t = 0; t < tiles; ++t) {
      const auto& tb = r.tile_bounds[t];
      int n = 0;
      for (size_t i = 0; i < rects.size(); ++i) {
        const auto& rc = rects[i];
        if (rc[1] < tb[0] || rc[0] > tb[1] || rc[3] < tb[2] || rc[2] > tb[3]) continue;
        tile_boxes[t * stride + static_cast<size_t>(n)] = ids_in_view[i];
        tile_near[t * stride + static_cast<size_t>(n)] = near_in_view[i];
        ++n;
      }
      tile_counts[t] = n;
    }
  }
  auto tile_of = [&](int u, int v) {
    return static_cast<size_t>((v / Impl::kTile) * r.tiles_x + u / Impl::kTile);
  };

  // The colour of one ray (camera-frame direction (x, y, 1) and per-sample
  // footprint derivatives); returns the surface/panel id, writes t.
  auto trace_shade = [&](size_t tile,
                         double x,
                         double y,
                         double dxx,
                         double dxy,
                         double dyx,
                         double dyy,
                         float* rgb,
                         double* t_out) -> int {
    const Eigen::Vector3d d = R.col(0) * x + R.col(1) * y + R.col(2);
    const Eigen::Vector3d inv = SafeInverse(d);
    int surf = -1;
    const double t = scene.Trace(
        o, d, inv, &tile_boxes[tile * stride], &tile_near[tile * stride], tile_counts[tile], &surf);
    *t_out = surf >= 0 ? t : 0.0;
    if (surf < 0) {
      rgb[0] = rgb[1] = rgb[2] = 0;
      return -1;
    }
    const int k = scene.surfaces[static_cast<size_t>(surf)].axis;
    const Eigen::Vector3d P = o + t * d;
    const Eigen::Vector3d ddx = R.col(0) * dxx + R.col(1) * dxy;
    const Eigen::Vector3d ddy = R.col(0) * dyx + R.col(1) * dyy;
    const Eigen::Vector3d dpdx = t * (ddx - (ddx[k] * inv[k]) * d);
    const Eigen::Vector3d dpdy = t * (ddy - (ddy[k] * inv[k]) * d);
    const int panel = scene.Shade(surf, P, dpdx, dpdy, max_aniso, lod_bias, rgb);
    return surf * 4096 + (panel & 4095);
  };

  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      float* dep = depth_m->ptr<float>(v);
      const float* ray = &r.rays[static_cast<size_t>(v) * static_cast<size_t>(width) * 6];
      if (!colour) {
        for (int u = 0; u < width; ++u, ray += 6) {
          const Eigen::Vector3d d = R.col(0) * ray[0] + R.col(1) * ray[1] + R.col(2);
          const size_t tile = tile_of(u, v);
          int surf = -1;
          const double t = scene.Trace(o,
                                       d,
                                       SafeInverse(d),
                                       &tile_boxes[tile * stride],
                                       &tile_near[tile * stride],
                                       tile_counts[tile],
                                       &surf);
          dep[u] = surf >= 0 ? static_cast<float>(t) : 0.f;
        }
        continue;
      }
      float* out = bgr->ptr<float>(v);
      int* id = ids.ptr<int>(v);
      for (int u = 0; u < width; ++u, ray += 6) {
        double t = 0;
        id[u] = trace_shade(tile_of(u, v), ray[0], ray[1], ray[2], ray[3], ray[4], ray[5], out + 3 * u, &t);
        dep[u] = static_cast<float>(t);  // the ray's z component is 1
      }
    }
  });
  if (!colour) return;

  // Edge pixels: n x n samples (n = 2: the rotated-grid pattern, which
  // gives near-vertical and near-horizontal edges four distinct offsets).
  const int n = options_.edge_supersampling;
  if (n <= 1) return;
  std::vector<std::pair<double, double>> offsets;
  if (n == 2) {
    offsets = {{0.125, 0.375}, {0.375, -0.125}, {-0.125, -0.375}, {-0.375, 0.125}};
  } else {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) offsets.emplace_back((i + 0.5) / n - 0.5, (j + 0.5) / n - 0.5);
    }
  }
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      float* out = bgr->ptr<float>(v);
      const int* id = ids.ptr<int>(v);
      const int* id_up = ids.ptr<int>(std::max(v - 1, 0));
      const int* id_down = ids.ptr<int>(std::min(v + 1, height - 1));
      const float* ray = &r.rays[static_cast<size_t>(v) * static_cast<size_t>(width) * 6];
      for (int u = 0; u < width; ++u) {
        const int c = id[u];
        const bool edge = id_up[u] != c || id_down[u] != c || (u > 0 && id[u - 1] != c) ||
                          (u + 1 < width && id[u + 1] != c);
        if (!edge) continue;
        const float* p = ray + 6 * u;
        const size_t tile = tile_of(u, v);
        const double inv_n = 1.0 / n;
        float sum[3] = {0, 0, 0};
        for (const auto& [ox, oy] : offsets) {
          float rgb[3];
          double t = 0;
          trace_shade(tile,
                      p[0] + ox * p[2] + oy * p[4],
                      p[1] + ox * p[3] + oy * p[5],
                      p[2] * inv_n,
                      p[3] * inv_n,
                      p[4] * inv_n,
                      p[5] * inv_n,
                      rgb,
                      &t);
          for (int ch = 0; ch < 3; ++ch) sum[ch] += rgb[ch];
        }
        const float w = static_cast<float>(1.0 / static_cast<double>(offsets.size()));
        for (int ch = 0; ch < 3; ++ch) out[3 * u + ch] = sum[ch] * w;
      }
    }
  });
}

cv::Mat RgbdRenderer::RenderDepth(const Eigen::Isometry3d& world_from_cam) const {
  cv::Mat depth;
  RenderInto(world_from_cam, nullptr, &depth);
  return depth;
}

RenderedRgbd RgbdRenderer::Render(const Eigen::Isometry3d& world_from_cam) const {
  RenderedRgbd out;
  RenderInto(world_from_cam, &out.bgr, &out.depth_m);
  return out;
}

RenderedRgbd RgbdRenderer::RenderBlurred(const std::function<Eigen::Isometry3d(double)>& pose_at) const {
  const int n = options_.motion_blur_samples;
  if (n <= 1) return Render(pose_at(0.0));
  RenderedRgbd out;
  cv::Mat sum, bgr, depth;
  for (int i = 0; i < n; ++i) {
    const double s = options_.exposure_s * ((i + 0.5) / n - 0.5);
    RenderInto(pose_at(s), &bgr, &depth);
    if (i == 0) {
      sum = bgr.clone();
    } else {
      sum += bgr;
    }
    if (2 * i + 1 == n) out.depth_m = depth.clone();  // the middle sample is at s = 0
  }
  out.bgr = sum / n;
  if (out.depth_m.empty()) {
    cv::Mat centre_bgr;
    RenderInto(pose_at(0.0), &centre_bgr, &out.depth_m);
  }
  return out;
}

// ---------------------------------------------------------------------------
// Depth model.

cv::Mat ApplyKinectDepthModel(const cv::Mat& depth_m, const KinectDepthOptions& options, uint64_t seed) {
  options.Validate();
  LOWVIS_CHECK_ARG(depth_m.type() == CV_32FC1,
                   "depth_m",
                   "CV_32FC1",
                   depth_m.empty() ? "empty" : std::to_string(depth_m.type()));
  const int width = depth_m.cols, height = depth_m.rows;
  cv::Mat out(height, width, CV_16UC1);
  const float jump = static_cast<float>(1.0 + options.edge_jump);
  const float min_z = static_cast<float>(options.min_depth_m),
              max_z = static_cast<float>(options.max_depth_m);
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& range) {
    std::vector<float> zeros(static_cast<size_t>(width) + 4, 0.f);
    for (int v = range.start; v < range.end; ++v) {
      StreamRng rng(HashCombine(seed, static_cast<uint64_t>(v)));
      // Rows v-2..v+2 (a row of zeros outside the image).
      const float* rows[5];
      for (int j = 0; j < 5; ++j) {
        const int vv = v + j - 2;
        rows[j] = vv >= 0 && vv < height ? depth_m.ptr<float>(vv) : zeros.data();
      }
      const float* row = rows[2];
      uint16_t* o = out.ptr<uint16_t>(v);
      auto near_side = [&](float z, float q) { return q > 0 && (q > z * jump || z > q * jump); };
      // The shadow: the neighbour q1 is itself the far side of a jump from q2.
      auto far_side = [&](float q1, float q2) { return q2 > 0 && q1 > q2 * jump; };
      for (int u = 0; u < width; ++u) {
        const float z = row[u];
        o[u] = 0;
        if (!(z >= min_z && z <= max_z)) continue;  // also NaN and 0
        const float left = u > 0 ? row[u - 1] : 0.f, right = u + 1 < width ? row[u + 1] : 0.f;
        const float left2 = u > 1 ? row[u - 2] : 0.f, right2 = u + 2 < width ? row[u + 2] : 0.f;
        const float up = rows[1][u], down = rows[3][u];
        // A jump to a 4-neighbour either way, or one pixel into the shadow.
        if (near_side(z, left) || near_side(z, right) || near_side(z, up) || near_side(z, down) ||
            far_side(left, left2) || far_side(right, right2) || far_side(up, rows[0][u]) ||
            far_side(down, rows[4][u])) {
          continue;
        }
        double measured = z;
        if (options.noise) {
          const double dz = z - options.sigma_z0_m;
          measured +=
              (options.sigma_a_m + options.sigma_b_per_m * dz * dz) * static_cast<double>(rng.Normal());
        }
        if (measured < options.min_depth_m || measured > options.max_depth_m) continue;
        const long q = static_cast<long>(measured * options.depth_scale + 0.5);  // measured > 0
        o[u] = static_cast<uint16_t>(std::min<long>(std::max<long>(q, 1), 65535));
      }
    }
  });
  return out;
}

// ---------------------------------------------------------------------------
// Trajectories and layouts.

Trajectory ResampleTrajectory(const Trajectory& trajectory, double rate_hz, double seconds) {
  CheckTrajectory(trajectory);
  LOWVIS_CHECK_ARG(std::isfinite(rate_hz) && rate_hz > 0, "rate_hz", "> 0", rate_hz);
  LOWVIS_CHECK_ARG(std::isfinite(seconds) && seconds >= 0, "seconds", ">= 0", seconds);
  const double t0 = trajectory.front().timestamp;
  const double span = trajectory.back().timestamp - t0;
  int64_t count = static_cast<int64_t>(std::floor(span * rate_hz + 1e-9)) + 1;
  if (seconds > 0) count = std::min<int64_t>(count, std::max<int64_t>(1, std::llround(seconds * rate_hz)));
  Trajectory out;
  out.reserve(static_cast<size_t>(count));
  for (int64_t k = 0; k < count; ++k) {
    const double t = t0 + static_cast<double>(k) / rate_hz;
    out.push_back({t, InterpolatePose(trajectory, t)});
  }
  return out;
}

Trajectory MakeRoomLoopTrajectory(const RoomLoopOptions& options,
                                  double rate_hz,
                                  double seconds,
                                  double start_time) {
  options.Validate();
  LOWVIS_CHECK_ARG(std::isfinite(rate_hz) && rate_hz > 0, "rate_hz", "> 0", rate_hz);
  LOWVIS_CHECK_ARG(std::isfinite(seconds) && seconds >= 0, "seconds", ">= 0", seconds);
  const double duration = LoopDuration(options, seconds);
  const RoomLoop loop(options, duration);
  const int64_t count = std::max<int64_t>(2, std::llround(duration * rate_hz));
  Trajectory out;
  out.reserve(static_cast<size_t>(count));
  for (int64_t k = 0; k < count; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    out.push_back({start_time + t, loop.Pose(t)});
  }
  return out;
}

SceneLayout MakeRoomAroundTrajectory(const Trajectory& path,
                                     uint64_t seed,
                                     double margin_m,
                                     double clearance_m,
                                     const Eigen::Vector2d& room_min_size) {
  LOWVIS_CHECK_ARG(!path.empty(), "path", "at least one pose", 0);
  LOWVIS_CHECK_ARG(std::isfinite(margin_m) && margin_m > 0, "margin_m", "> 0", margin_m);
  LOWVIS_CHECK_ARG(std::isfinite(clearance_m) && clearance_m >= 0, "clearance_m", ">= 0", clearance_m);
  LOWVIS_CHECK_ARG(room_min_size.allFinite() && room_min_size.minCoeff() > 0,
                   "room_min_size",
                   "positive sizes",
                   room_min_size.transpose());
  std::vector<Eigen::Vector3d> positions;
  for (const StampedPose& p : path) {
    LOWVIS_CHECK_ARG(p.world_from_cam.matrix().allFinite(), "path", "finite poses", "a non-finite value");
    positions.push_back(p.world_from_cam.translation());
  }
  Eigen::Vector3d lo = positions[0], hi = positions[0];
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3d& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    centroid += p.head<2>();
  }
  centroid /= static_cast<double>(positions.size());

  SceneLayout layout;
  const double floor_z = lo.z() > 0.6 ? 0.0 : lo.z() - 1.4;
  const double ceiling_z = std::max(floor_z + 2.7, hi.z() + 0.8);
  for (int k = 0; k < 2; ++k) {
    double a = lo[k] - margin_m, b = hi[k] + margin_m;
    if (b - a < room_min_size[k]) {
      const double c = 0.5 * (a + b);
      a = c - 0.5 * room_min_size[k];
      b = c + 0.5 * room_min_size[k];
    }
    layout.room.min[k] = a;
    layout.room.max[k] = b;
  }
  layout.room.min.z() = floor_z;
  layout.room.max.z() = ceiling_z;
  const SceneBox& room = layout.room;

  Rng rng(HashCombine(seed, 0x51A7ULL));
  auto clear_of_path = [&](const SceneBox& b, double clearance) {
    for (const Eigen::Vector3d& p : positions) {
      if (PointBoxDistance(p, b) < clearance) return false;
    }
    return true;
  };
  auto fits = [&](const SceneBox& b, double clearance) {
    for (int k = 0; k < 3; ++k) {
      if (b.min[k] < room.min[k] - 1e-9 || b.max[k] > room.max[k] + 1e-9) return false;
    }
    for (const SceneBox& other : layout.boxes) {
      if (BoxesOverlap(b, other, 0.05)) return false;
    }
    return clear_of_path(b, clearance);
  };
  // Objects on a desk top: a monitor-like panel and a few smaller boxes.
  auto add_desk_objects = [&](const SceneBox& desk) {
    const double top = desk.max.z();
    const Eigen::Vector2d size = (desk.max - desk.min).head<2>();
    std::vector<SceneBox> placed;
    const int wanted = rng.UniformInt(2, 4);
    for (int attempt = 0; attempt < 40 && static_cast<int>(placed.size()) < wanted; ++attempt) {
      double sx, sy, sz;
      if (placed.empty()) {  // monitor: wide, thin, tall
        const bool along_x = size.x() >= size.y();
        sx = along_x ? rng.Uniform(0.4, 0.6) : rng.Uniform(0.05, 0.08);
        sy = along_x ? rng.Uniform(0.05, 0.08) : rng.Uniform(0.4, 0.6);
        sz = rng.Uniform(0.3, 0.45);
      } else {
        sx = rng.Uniform(0.12, 0.4);
        sy = rng.Uniform(0.12, 0.35);
        sz = rng.Uniform(0.04, 0.3);
      }
      if (sx > size.x() - 0.1 || sy > size.y() - 0.1) continue;
      const double x = rng.Uniform(desk.min.x() + 0.05, desk.max.x() - 0.05 - sx);
      const double y = rng.Uniform(desk.min.y() + 0.05, desk.max.y() - 0.05 - sy);
      const SceneBox b = MakeBox(x, y, top, x + sx, y + sy, std::min(top + sz, room.max.z() - 0.05));
      bool ok = clear_of_path(b, clearance_m);
      for (const SceneBox& p : placed) ok = ok && !BoxesOverlap(b, p, 0.03);
      if (ok) placed.push_back(b);
    }
    layout.boxes.insert(layout.boxes.end(), placed.begin(), placed.end());
  };
  auto try_desk = [&](const Eigen::Vector2d& centre, double hx, double hy) {
    for (int shrink = 0; shrink < 6; ++shrink, hx *= 0.85, hy *= 0.85) {
      if (std::min(hx, hy) < 0.2) break;
      const SceneBox desk = MakeBox(centre.x() - hx,
                                    centre.y() - hy,
                                    floor_z,
                                    centre.x() + hx,
                                    centre.y() + hy,
                                    floor_z + rng.Uniform(0.72, 0.76));
      if (fits(desk, clearance_m)) {
        layout.boxes.push_back(desk);
        add_desk_objects(desk);
        return true;
      }
    }
    return false;
  };

  // 1. A desk where the camera circles.
  double clear = kInf;
  for (const Eigen::Vector3d& p : positions) clear = std::min(clear, (p.head<2>() - centroid).norm());
  if (clear >= 1.2) {
    const bool long_x = (hi.x() - lo.x()) >= (hi.y() - lo.y());
    const double a = std::min(0.8, 0.7 * (clear - clearance_m)),
                 b = std::min(0.45, 0.5 * (clear - clearance_m));
    try_desk(centroid, long_x ? a : b, long_x ? b : a);
  }
  // 2. A desk where the camera mostly looks: the median floor point of the
  // optical axes that point down.
  {
    std::vector<double> xs, ys;
    Eigen::Vector2d mean_dir = Eigen::Vector2d::Zero();
    for (const StampedPose& p : path) {
      const Eigen::Vector3d axis = p.world_from_cam.linear().col(2);
      const Eigen::Vector3d c = p.world_from_cam.translation();
      if (axis.z() < -0.2) {
        const double t = (floor_z + 0.75 - c.z()) / axis.z();
        if (t > 0) {
          xs.push_back(c.x() + t * axis.x());
          ys.push_back(c.y() + t * axis.y());
          mean_dir += axis.head<2>();
        }
      }
    }
    if (xs.size() * 2 >= path.size()) {
      std::nth_element(xs.begin(), xs.begin() + static_cast<ptrdiff_t>(xs.size() / 2), xs.end());
      std::nth_element(ys.begin(), ys.begin() + static_cast<ptrdiff_t>(ys.size() / 2), ys.end());
      Eigen::Vector2d target(xs[xs.size() / 2], ys[ys.size() / 2]);
      const Eigen::Vector2d dir = mean_dir.norm() > 1e-9 ? mean_dir.normalized() : Eigen::Vector2d(1, 0);
      const bool long_x = std::abs(dir.y()) > std::abs(dir.x());  // long side across the view
      bool overlaps_existing = false;
      for (const SceneBox& b : layout.boxes) {
        overlaps_existing =
            overlaps_existing || (target.x() > b.min.x() - 0.5 && target.x() < b.max.x() + 0.5 &&
                                  target.y() > b.min.y() - 0.5 && target.y() < b.max.y() + 0.5);
      }
      for (int step = 0; step < 10 && !overlaps_existing; ++step, target += 0.1 * dir) {
        if (try_desk(target, long_x ? 0.7 : 0.4, long_x ? 0.4 : 0.7)) break;
      }
    }
  }
  // 3. Cabinets and shelves along the walls.
  for (int wall = 0; wall < 4; ++wall) {
    const int along = wall < 2 ? 1 : 0;  // walls 0/1: x = min/max (run along y)
    const int across = 1 - along;
    const bool at_max = wall % 2 == 1;
    double s = room.min[along] + rng.Uniform(0.0, 0.8);
    while (s < room.max[along] - 0.5) {
      const double width = rng.Uniform(0.5, 1.5);
      const double depth = rng.Uniform(0.35, 0.6);
      const double h = rng.Uniform(0.0, 1.0) < 0.5 ? rng.Uniform(0.45, 1.0) : rng.Uniform(1.2, 2.1);
      const double e = std::min(s + width, room.max[along] - 0.01);
      const double wall_c = at_max ? room.max[across] - 0.002 : room.min[across] + 0.002;
      const double inner = at_max ? wall_c - depth : wall_c + depth;
      SceneBox b;
      b.min[along] = s;
      b.max[along] = e;
      b.min[across] = std::min(wall_c, inner);
      b.max[across] = std::max(wall_c, inner);
      b.min.z() = floor_z;
      b.max.z() = std::min(floor_z + h, room.max.z() - 0.05);
      if (e - s > 0.3 && fits(b, clearance_m + 0.2)) {
        layout.boxes.push_back(b);
        if (b.max.z() - floor_z < 1.05 && rng.Uniform(0, 1) < 0.6) add_desk_objects(b);
      }
      s = e + rng.Uniform(0.15, 1.4);
    }
  }
  // 4. A few free-standing boxes (bins, chairs, crates).
  for (int attempt = 0, added = 0; attempt < 60 && added < 5; ++attempt) {
    const double sx = rng.Uniform(0.3, 0.7), sy = rng.Uniform(0.3, 0.7), sz = rng.Uniform(0.3, 0.9);
    const double x = rng.Uniform(room.min.x() + 0.1, room.max.x() - 0.1 - sx);
    const double y = rng.Uniform(room.min.y() + 0.1, room.max.y() - 0.1 - sy);
    const SceneBox b = MakeBox(x, y, floor_z, x + sx, y + sy, floor_z + sz);
    if (fits(b, clearance_m + 0.3)) {
      layout.boxes.push_back(b);
      ++added;
    }
  }
  return layout;
}

// ---------------------------------------------------------------------------
// A fast PNG encoder.

namespace {

uint32_t Crc32(const uint8_t* data, size_t n, uint32_t crc = 0) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

uint32_t Adler32(const uint8_t* data, size_t n) {
  uint32_t a = 1, b = 0;
  while (n > 0) {
    const size_t chunk = std::min<size_t>(n, 5552);  // no overflow before the modulo
    for (size_t i = 0; i < chunk; ++i) {
      a += data[i];
      b += a;
    }
    a %= 65521;
    b %= 65521;
    data += chunk;
    n -= chunk;
  }
  return (b << 16) | a;
}

// Huffman code lengths for `freq` (0 = unused), at most `max_bits` long:
// Huffman's construction, repeated on flattened counts while too long.
std::vector<int> HuffmanLengths(std::vector<uint64_t> freq, int max_bits) {
  const size_t n = freq.size();
  std::vector<int> lengths(n, 0);
  for (;;) {
    std::vector<uint64_t> weight;
    std::vector<int> parent;
    using Item = std::pair<uint64_t, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    std::vector<int> leaf_node(n, -1);
    for (size_t i = 0; i < n; ++i) {
      if (freq[i] == 0) continue;
      leaf_node[i] = static_cast<int>(weight.size());
      queue.emplace(freq[i], static_cast<int>(weight.size()));
      weight.push_back(freq[i]);
      parent.push_back(-1);
    }
    if (weight.size() == 1) {  // one symbol: give it a 1-bit code
      for (size_t i = 0; i < n; ++i) lengths[i] = leaf_node[i] >= 0 ? 1 : 0;
      return lengths;
    }
    while (queue.size() > 1) {
      const Item a = queue.top();
      queue.pop();
      const Item b = queue.top();
      queue.pop();
      const int node = static_cast<int>(weight.size());
      weight.push_back(a.first + b.first);
      parent.push_back(-1);
      parent[static_cast<size_t>(a.second)] = node;
      parent[static_cast<size_t>(b.second)] = node;
      queue.emplace(a.first + b.first, node);
    }
    int longest = 0;
    for (size_t i = 0; i < n; ++i) {
      int depth = 0;
      for (int v = leaf_node[i]; v >= 0 && parent[static_cast<size_t>(v)] >= 0;
           v = parent[static_cast<size_t>(v)]) {
        ++depth;
      }
      lengths[i] = leaf_node[i] >= 0 ? depth : 0;
      longest = std::max(longest, lengths[i]);
    }
    if (longest <= max_bits) return lengths;
    for (uint64_t& f : freq) {
      if (f > 0) f = (f >> 1) | 1;
    }
  }
}

// Canonical codes (RFC 1951, 3.2.2), bit-reversed for the LSB-first stream.
std::vector<uint32_t> CanonicalCodes(const std::vector<int>& lengths) {
  int max_bits = 0;
  for (int l : lengths) max_bits = std::max(max_bits, l);
  std::vector<uint32_t> count(static_cast<size_t>(max_bits) + 1, 0),
      next(static_cast<size_t>(max_bits) + 2, 0);
  for (int l : lengths) {
    if (l > 0) ++count[static_cast<size_t>(l)];
  }
  uint32_t code = 0;
  for (int bits = 1; bits <= max_bits; ++bits) {
    code = (code + count[static_cast<size_t>(bits - 1)]) << 1;
    next[static_cast<size_t>(bits)] = code;
  }
  std::vector<uint32_t> codes(lengths.size(), 0);
  for (size_t i = 0; i < lengths.size(); ++i) {
    const int l = lengths[i];
    if (l == 0) continue;
    const uint32_t c = next[static_cast<size_t>(l)]++;
    uint32_t reversed = 0;
    for (int b = 0; b < l; ++b) reversed |= ((c >> b) & 1u) << (l - 1 - b);
    codes[i] = reversed;
  }
  return codes;
}

// Appends bits LSB first; whole 32-bit words at a time.
class BitWriter {
 public:
  explicit BitWriter(std::vector<uint8_t>* out) : out_(out) {}
  void Put(uint32_t bits, int count) {
    buffer_ |= static_cast<uint64_t>(bits) << filled_;
    filled_ += count;
    if (filled_ >= 32) {
      const uint32_t word = static_cast<uint32_t>(buffer_);
      const uint8_t bytes[4] = {static_cast<uint8_t>(word),
                                static_cast<uint8_t>(word >> 8),
                                static_cast<uint8_t>(word >> 16),
                                static_cast<uint8_t>(word >> 24)};
      out_->insert(out_->end(), bytes, bytes + 4);
      buffer_ >>= 32;
      filled_ -= 32;
    }
  }
  void Flush() {
    while (filled_ > 0) {
      out_->push_back(static_cast<uint8_t>(buffer_));
      buffer_ >>= 8;
      filled_ -= 8;
    }
    buffer_ = 0;
    filled_ = 0;
  }

 private:
  std::vector<uint8_t>* out_;
  uint64_t buffer_ = 0;
  int filled_ = 0;
};

void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<uint8_t>(v >> s));
}

void PutChunk(std::vector<uint8_t>* out, const char* type, const std::vector<uint8_t>& data) {
  PutU32(out, static_cast<uint32_t>(data.size()));
  const size_t start = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data.begin(), data.end());
  PutU32(out, Crc32(out->data() + start, out->size() - start));
}

// The Sub, Up and Paeth residuals of one row `x` above row `up` (kBpp
// bytes per pixel; simple loops, which the compiler vectorises).
template <size_t kBpp>
void FilterRow(const uint8_t* __restrict x,
               const uint8_t* __restrict up,
               uint8_t* __restrict sub,
               uint8_t* __restrict vert,
               uint8_t* __restrict paeth,
               size_t n) {
  const size_t head = std::min(kBpp, n);
  for (size_t i = 0; i < head; ++i) {  // no left neighbour: a = c = 0, Paeth predicts b
    sub[i] = x[i];
    vert[i] = static_cast<uint8_t>(x[i] - up[i]);
    paeth[i] = static_cast<uint8_t>(x[i] - up[i]);
  }
  for (size_t i = head; i < n; ++i) {
    const int a = x[i - kBpp], b = up[i], c = up[i - kBpp];
    const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
    const int predictor = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
    sub[i] = static_cast<uint8_t>(x[i] - a);
    vert[i] = static_cast<uint8_t>(x[i] - b);
    paeth[i] = static_cast<uint8_t>(x[i] - predictor);
  }
}

}  // namespace

std::vector<uint8_t> EncodeFastPng(const cv::Mat& image) {
  LOWVIS_CHECK_ARG(image.type() == CV_8UC3 || image.type() == CV_16UC1,
                   "image",
                   "CV_8UC3 (BGR) or CV_16UC1",
                   image.empty() ? std::string("an empty image") : TypeName(image.type()));
  const bool colour = image.type() == CV_8UC3;
  const size_t width = static_cast<size_t>(image.cols), height = static_cast<size_t>(image.rows);
  const size_t bpp = colour ? 3 : 2, row_bytes = width * bpp;
  // Filtered scanlines: per row the one of Sub, Up and Paeth with the
  // smallest sum of absolute residuals (libpng's heuristic).
  std::vector<uint8_t> raw((row_bytes + 1) * height);
  std::vector<uint8_t> prev(row_bytes, 0), cur(row_bytes), candidate[3];
  for (auto& c : candidate) c.resize(row_bytes);
  for (size_t y = 0; y < height; ++y) {
    if (colour) {
      const uint8_t* p = image.ptr<uint8_t>(static_cast<int>(y));
      for (size_t x = 0; x < width; ++x) {
        cur[3 * x] = p[3 * x + 2];  // BGR -> RGB
        cur[3 * x + 1] = p[3 * x + 1];
        cur[3 * x + 2] = p[3 * x];
      }
    } else {
      const uint16_t* p = image.ptr<uint16_t>(static_cast<int>(y));
      for (size_t x = 0; x < width; ++x) {
        cur[2 * x] = static_cast<uint8_t>(p[x] >> 8);  // big-endian
        cur[2 * x + 1] = static_cast<uint8_t>(p[x]);
      }
    }
    if (colour) {
      FilterRow<3>(
          cur.data(), prev.data(), candidate[0].data(), candidate[1].data(), candidate[2].data(), row_bytes);
    } else {
      FilterRow<2>(
          cur.data(), prev.data(), candidate[0].data(), candidate[1].data(), candidate[2].data(), row_bytes);
    }
    uint32_t cost[3] = {0, 0, 0};
    for (int f = 0; f < 3; ++f) {
      const int8_t* r = reinterpret_cast<const int8_t*>(candidate[f].data());
      uint32_t sum = 0;
      for (size_t i = 0; i < row_bytes; ++i) sum += static_cast<uint32_t>(std::abs(static_cast<int>(r[i])));
      cost[f] = sum;
    }
    const int best = cost[0] <= cost[1] && cost[0] <= cost[2] ? 0 : (cost[1] <= cost[2] ? 1 : 2);
    uint8_t* dst = &raw[y * (row_bytes + 1)];
    dst[0] = static_cast<uint8_t>(best == 0 ? 1 : (best == 1 ? 2 : 4));  // Sub, Up, Paeth
    std::copy(candidate[best].begin(), candidate[best].end(), dst + 1);
    std::swap(prev, cur);
  }
  // zlib stream: one final deflate block with dynamic Huffman codes over
  // literals only (as zlib's Z_HUFFMAN_ONLY).
  std::vector<uint64_t> freq(257, 0);
  {
    std::vector<uint32_t> partial(4 * 256, 0);  // four tables: fewer store-to-load stalls
    size_t i = 0;
    for (; i + 4 <= raw.size(); i += 4) {
      ++partial[raw[i]];
      ++partial[256 + raw[i + 1]];
      ++partial[512 + raw[i + 2]];
      ++partial[768 + raw[i + 3]];
    }
    for (; i < raw.size(); ++i) ++partial[raw[i]];
    for (size_t k = 0; k < 256; ++k)
      freq[k] = partial[k] + partial[256 + k] + partial[512 + k] + partial[768 + k];
  }
  freq[256] = 1;  // end of block
  const std::vector<int> lit_lengths = HuffmanLengths(freq, 15);
  const std::vector<uint32_t> lit_codes = CanonicalCodes(lit_lengths);
  // Code lengths of 257 literal/length codes and one unused distance code,
  // sent as plain code-length symbols 0..15.
  std::vector<int> sequence(lit_lengths);
  sequence.push_back(0);
  std::vector<uint64_t> cl_freq(19, 0);
  for (int l : sequence) ++cl_freq[static_cast<size_t>(l)];
  const std::vector<int> cl_lengths = HuffmanLengths(cl_freq, 7);
  const std::vector<uint32_t> cl_codes = CanonicalCodes(cl_lengths);
  static const int kOrder[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  int hclen = 19;
  while (hclen > 4 && cl_lengths[static_cast<size_t>(kOrder[hclen - 1])] == 0) --hclen;

  std::vector<uint8_t> z;
  z.reserve(raw.size() / 2 + 1024);
  z.push_back(0x78);
  z.push_back(0x01);
  BitWriter bits(&z);
  bits.Put(1, 1);  // BFINAL
  bits.Put(2, 2);  // dynamic Huffman codes
  bits.Put(0, 5);  // HLIT: 257 codes
  bits.Put(0, 5);  // HDIST: 1 code
  bits.Put(static_cast<uint32_t>(hclen - 4), 4);
  for (int i = 0; i < hclen; ++i)
    bits.Put(static_cast<uint32_t>(cl_lengths[static_cast<size_t>(kOrder[i])]), 3);
  for (int l : sequence) {
    bits.Put(cl_codes[static_cast<size_t>(l)], cl_lengths[static_cast<size_t>(l)]);
  }
  for (const uint8_t b : raw) bits.Put(lit_codes[b], lit_lengths[b]);
  bits.Put(lit_codes[256], lit_lengths[256]);
  bits.Flush();
  PutU32(&z, Adler32(raw.data(), raw.size()));

  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<uint8_t> ihdr;
  PutU32(&ihdr, static_cast<uint32_t>(width));
  PutU32(&ihdr, static_cast<uint32_t>(height));
  ihdr.push_back(colour ? 8 : 16);  // bit depth
  ihdr.push_back(colour ? 2 : 0);   // RGB or grey
  ihdr.push_back(0);                // deflate
  ihdr.push_back(0);                // adaptive filters
  ihdr.push_back(0);                // no interlace
  PutChunk(&png, "IHDR", ihdr);
  PutChunk(&png, "IDAT", z);
  PutChunk(&png, "IEND", {});
  return png;
}

// ---------------------------------------------------------------------------
// Writing a sequence.

namespace {

std::string StampText(int64_t us) {
  char buf[40];
  std::snprintf(buf,
                sizeof(buf),
                "%lld.%06lld",
                static_cast<long long>(us / 1000000),
                static_cast<long long>(us % 1000000));
  return buf;
}

void WriteTextFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw IoError(path.string(), "cannot open for writing");
  out << text;
  out.flush();
  if (!out) throw IoError(path.string(), "write failed");
}

// compression < 0: EncodeFastPng; else cv::imwrite at that level.
void WritePng(const std::string& path, const cv::Mat& image, int compression) {
  if (compression < 0) {
    const std::vector<uint8_t> png = EncodeFastPng(image);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path, "cannot open for writing");
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    out.flush();
    if (!out) throw IoError(path, "write failed");
    return;
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path, image, {cv::IMWRITE_PNG_COMPRESSION, compression});
  } catch (const cv::Exception& e) {
    throw IoError(path, std::string("cannot write image: ") + e.what());
  }
  if (!ok) throw IoError(path, "cannot write image");
}

// Checks that `dir` may be written: absent, or (with force) an empty folder
// or a TUM sequence folder.
void CheckOutputDir(const std::string& dir, bool force) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec)) throw IoError(dir, "exists and is not a directory");
  if (!force) throw IoError(dir, "exists (pass --force to replace it)");
  const bool empty = fs::is_empty(dir, ec);
  const bool sequence =
      fs::exists(fs::path(dir) / "rgb.txt", ec) || fs::exists(fs::path(dir) / "depth.txt", ec);
  if (!empty && !sequence) {
    throw IoError(
        dir, "exists and is not a TUM sequence folder (no rgb.txt or depth.txt); refusing to replace it");
  }
}

std::string TrajectoryLines(const Trajectory& traj) {
  // FormatTumTrajectory's lines without any comment lines of its own.
  std::istringstream in(FormatTumTrajectory(traj));
  std::string line, out;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    out += line;
    out += '\n';
  }
  return out;
}

}  // namespace

RgbdSequenceSummary WriteSyntheticRgbdSequence(const std::string& dir,
                                               const RgbdSequenceOptions& options,
                                               bool force) {
  options.Validate();
  // The folder by its own name ("seq/" -> "seq"); ".", ".." and "/" are refused.
  fs::path target = fs::path(dir).lexically_normal();
  if (target.filename().empty() && target.has_parent_path()) target = target.parent_path();
  const std::string name = target.filename().string();
  LOWVIS_CHECK_ARG(
      !name.empty() && name != "." && name != "..", "dir", "a folder path ending in a name", "'" + dir + "'");
  const Timer total_timer;
  CheckOutputDir(target.string(), force);

  // Frame stamps (whole microseconds) and poses.
  std::function<Eigen::Isometry3d(double)> pose_at;
  int64_t start_us = 0;
  int64_t count = 0;
  std::unique_ptr<RoomLoop> loop;
  if (options.loop_room) {
    const double duration = LoopDuration(options.loop, options.seconds);
    loop = std::make_unique<RoomLoop>(options.loop, duration);
    start_us = 1305031102175304LL;
    count = std::max<int64_t>(2, std::llround(duration * options.rate_hz));
    const RoomLoop* l = loop.get();
    const double t0 = static_cast<double>(start_us) * 1e-6;
    pose_at = [l, t0](double t) { return l->Pose(t - t0); };
  } else {
    const Trajectory& traj = options.trajectory;
    start_us = std::llround(traj.front().timestamp * 1e6);
    const double span = traj.back().timestamp - static_cast<double>(start_us) * 1e-6;
    count = static_cast<int64_t>(std::floor(span * options.rate_hz + 1e-9)) + 1;
    if (options.seconds > 0) {
      count = std::min<int64_t>(count, std::max<int64_t>(1, std::llround(options.seconds * options.rate_hz)));
    }
    pose_at = [&traj](double t) { return InterpolatePose(traj, t); };
  }
  LOWVIS_CHECK_ARG(count >= 1 && count <= 1000000, "frames", "1 to 1000000 frames", count);
  std::vector<int64_t> rgb_us(static_cast<size_t>(count)), depth_us(static_cast<size_t>(count));
  Trajectory poses(static_cast<size_t>(count)), depth_poses(static_cast<size_t>(count));
  Rng stamp_rng(HashCombine(options.seed, 0xD17ULL));
  for (int64_t k = 0; k < count; ++k) {
    const size_t i = static_cast<size_t>(k);
    rgb_us[i] = start_us + std::llround(static_cast<double>(k) * 1e6 / options.rate_hz);
    depth_us[i] = rgb_us[i] + stamp_rng.UniformInt(2000, 8000);
    poses[i].timestamp = static_cast<double>(rgb_us[i]) * 1e-6;
    poses[i].world_from_cam = pose_at(poses[i].timestamp);
    depth_poses[i].timestamp = static_cast<double>(depth_us[i]) * 1e-6;
    depth_poses[i].world_from_cam =
        options.depth_at_depth_stamp ? pose_at(depth_poses[i].timestamp) : poses[i].world_from_cam;
  }
  // groundtruth.txt: the pose of every image written, colour and depth.
  Trajectory groundtruth = poses;
  if (options.depth_at_depth_stamp) {
    groundtruth.insert(groundtruth.end(), depth_poses.begin(), depth_poses.end());
    std::stable_sort(groundtruth.begin(), groundtruth.end(), [](const StampedPose& a, const StampedPose& b) {
      return a.timestamp < b.timestamp;
    });
  }

  // The scene.
  const std::vector<std::string> sources =
      options.textures.empty() ? DefaultTextureSources() : options.textures;
  if (sources.empty()) {
    throw IoError(DataRoot() + "/yorkurban", "no texture sources found (pass textures, or set LOWVIS_DATA)");
  }
  const std::vector<cv::Mat> photos = LoadTexturePhotos(sources);
  if (photos.empty()) throw IoError(sources.front(), "no usable texture photographs found");
  const double margin = options.loop_room ? options.loop.wall_margin_m : options.room_margin_m;
  const SceneLayout layout = MakeRoomAroundTrajectory(poses, options.seed, margin);
  std::vector<Eigen::Vector3d> viewpoints;
  for (const StampedPose& p : poses) viewpoints.push_back(p.world_from_cam.translation());
  const RgbdScene scene(layout, photos, options.seed, options.texture, viewpoints);
  const PinholeCamera camera = SyntheticFr1Camera(options.fr1_distortion);
  RgbdRenderOptions render = options.render;
  if (options.motion_blur) render.motion_blur_samples = std::max(render.motion_blur_samples, 5);
  const RgbdRenderer renderer(scene, camera, render);

  // Folder under a temporary name.
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw IoError(parent.string(), "cannot create directory: " + ec.message());
  const fs::path tmp = parent / ("." + target.filename().string() + ".make-rgbd-partial");
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp / "rgb", ec);
  if (!ec) fs::create_directories(tmp / "depth", ec);
  if (ec) throw IoError(tmp.string(), "cannot create directory: " + ec.message());

  RgbdSequenceSummary summary;
  summary.dir = dir;
  summary.frames = static_cast<int>(count);
  summary.seconds = static_cast<double>(rgb_us.back() - rgb_us.front()) * 1e-6;
  summary.textures = static_cast<int>(photos.size());
  summary.deck_entries_used = scene.deck_entries_used();
  summary.deck_size = scene.deck_size();
  summary.boxes = static_cast<int>(layout.boxes.size());
  summary.room_size = layout.room.max - layout.room.min;
  summary.camera = camera;

  // The lists name no TUM bag (the reader would take a camera from it):
  // camera.txt says which camera rendered the images.
  std::string rgb_list =
      "# color images\n# file: 'lowvis-make-rgbd (see camera.txt)'\n# timestamp filename\n";
  std::string depth_list =
      "# depth maps\n# file: 'lowvis-make-rgbd (see camera.txt)'\n# timestamp filename\n";
  std::vector<double> medians;
  double valid_sum = 0;
  double render_s = 0;
  try {
    std::future<void> writing;
    double log_gain = 0, log_target = 0;
    Rng exposure_rng(HashCombine(options.seed, 0xE4ULL));
    const double dt = 1.0 / options.rate_hz;
    double next_change = 0;
    for (int64_t k = 0; k < count; ++k) {
      const size_t i = static_cast<size_t>(k);
      const Timer frame_timer;
      const uint64_t frame_seed = HashCombine(options.seed, static_cast<uint64_t>(k) + 1);
      const double t = poses[i].timestamp;
      RenderedRgbd frame = renderer.RenderBlurred([&](double s) { return pose_at(t + s); });
      // Exposure: a gain that moves smoothly (time constant 0.3 s) towards a
      // target redrawn every 1-3 s, plus a 1 % flicker.
      double gain = 1.0;
      if (options.exposure_jitter) {
        const double time = static_cast<double>(k) * dt;
        if (time >= next_change) {
          log_target = std::log(exposure_rng.Uniform(0.75, 1.3));
          next_change = time + exposure_rng.Uniform(1.0, 3.0);
        }
        log_gain += (log_target - log_gain) * (1.0 - std::exp(-dt / 0.3));
        gain = std::exp(log_gain + exposure_rng.Normal(0, 0.01));
      }
      cv::Mat bgr8(frame.bgr.rows, frame.bgr.cols, CV_8UC3);
      const float g = static_cast<float>(gain);
      // Triangular noise from two bytes per channel: deviation 104.5 before scaling.
      const float noise_scale = static_cast<float>(options.rgb_noise_sigma / 104.5);
      cv::parallel_for_(cv::Range(0, bgr8.rows), [&](const cv::Range& range) {
        for (int v = range.start; v < range.end; ++v) {
          StreamRng rng(HashCombine(frame_seed ^ 0xC0105ULL, static_cast<uint64_t>(v)));
          const float* in = frame.bgr.ptr<float>(v);
          uint8_t* out = bgr8.ptr<uint8_t>(v);
          for (int u = 0; u < bgr8.cols; ++u) {
            const uint64_t bits = noise_scale > 0 ? rng.Next() : 0;
            for (int c = 0; c < 3; ++c) {
              const float n = noise_scale > 0 ? (static_cast<float>((bits >> (16 * c)) & 0xFF) +
                                                 static_cast<float>((bits >> (16 * c + 8)) & 0xFF) - 255.f) *
                                                    noise_scale
                                              : 0.f;
              out[3 * u + c] = cv::saturate_cast<uint8_t>(in[3 * u + c] * g + n);
            }
          }
        }
      });
      // Depth as a Kinect takes it: at its own stamp (or at the colour pose).
      const cv::Mat true_depth =
          options.depth_at_depth_stamp ? renderer.RenderDepth(depth_poses[i].world_from_cam) : frame.depth_m;
      cv::Mat depth16 = ApplyKinectDepthModel(true_depth, options.depth, frame_seed);
      render_s += frame_timer.ElapsedMs() / 1000.0;
      // Statistics.
      const int valid = cv::countNonZero(depth16);
      valid_sum += static_cast<double>(valid) / static_cast<double>(depth16.total());
      if (valid > 0) {
        std::vector<uint16_t> values;
        for (int v = 0; v < depth16.rows; v += 4) {
          const uint16_t* row = depth16.ptr<uint16_t>(v);
          for (int u = 0; u < depth16.cols; u += 4) {
            if (row[u] > 0) values.push_back(row[u]);
          }
        }
        if (!values.empty()) {
          std::nth_element(
              values.begin(), values.begin() + static_cast<ptrdiff_t>(values.size() / 2), values.end());
          medians.push_back(values[values.size() / 2] / options.depth.depth_scale);
        }
      }
      const std::string rgb_name = "rgb/" + StampText(rgb_us[i]) + ".png";
      const std::string depth_name = "depth/" + StampText(depth_us[i]) + ".png";
      rgb_list += StampText(rgb_us[i]) + " " + rgb_name + "\n";
      depth_list += StampText(depth_us[i]) + " " + depth_name + "\n";
      if (writing.valid()) writing.get();
      const int compression = options.png_compression;
      writing = std::async(std::launch::async,
                           [compression,
                            rgb_path = (tmp / rgb_name).string(),
                            depth_path = (tmp / depth_name).string(),
                            bgr8 = std::move(bgr8),
                            depth16 = std::move(depth16)] {
                             WritePng(rgb_path, bgr8, compression);
                             WritePng(depth_path, depth16, compression);
                           });
    }
    if (writing.valid()) writing.get();
    WriteTextFile(tmp / "rgb.txt", rgb_list);
    WriteTextFile(tmp / "depth.txt", depth_list);
    WriteTextFile(tmp / "groundtruth.txt",
                  "# ground truth trajectory\n# file: '" + options.source_name +
                      "'\n# timestamp tx ty tz qx qy qz qw\n" + TrajectoryLines(groundtruth));
    char cam[256];
    std::snprintf(cam,
                  sizeof(cam),
                  "%.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n",
                  camera.fx,
                  camera.fy,
                  camera.cx,
                  camera.cy,
                  camera.distortion[0],
                  camera.distortion[1],
                  camera.distortion[2],
                  camera.distortion[3],
                  camera.distortion[4]);
    WriteTextFile(tmp / "camera.txt", cam);
    if (fs::exists(target, ec)) {
      CheckOutputDir(target.string(), force);  // still replaceable
      fs::remove_all(target, ec);
      if (ec) throw IoError(dir, "cannot remove the old folder: " + ec.message());
    }
    fs::rename(tmp, target, ec);
    if (ec) throw IoError(dir, "cannot move the written folder into place: " + ec.message());
  } catch (...) {
    std::error_code ignore;
    fs::remove_all(tmp, ignore);
    throw;
  }
  summary.valid_depth_fraction = valid_sum / static_cast<double>(count);
  if (!medians.empty()) {
    std::nth_element(
        medians.begin(), medians.begin() + static_cast<ptrdiff_t>(medians.size() / 2), medians.end());
    summary.median_depth_m = medians[medians.size() / 2];
  }
  summary.render_ms_per_frame = 1000.0 * render_s / static_cast<double>(count);
  summary.total_s = total_timer.ElapsedMs() / 1000.0;
  return summary;
}

RgbdSequenceOptions SmallRoomLoopOptions(const std::vector<std::string>& textures) {
  RgbdSequenceOptions o;
  o.loop_room = true;
  o.loop.semi_axis_x_m = 1.3;
  o.loop.semi_axis_y_m = 1.0;
  o.loop.speed_mps = 0.45;
  o.rate_hz = 15;
  o.textures = textures;
  o.seed = 5;
  return o;
}

}  // namespace lowvis
