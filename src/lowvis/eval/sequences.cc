#include "lowvis/eval/sequences.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/eval/synthetic.h"

namespace lowvis {
namespace fs = std::filesystem;
namespace {

constexpr double kPi = 3.14159265358979323846;

// Twice the signed area of a polygon.
double Area2(const std::vector<cv::Point2f>& q) {
  double a = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    const cv::Point2f& p = q[i];
    const cv::Point2f& n = q[(i + 1) % q.size()];
    a += static_cast<double>(p.x) * n.y - static_cast<double>(n.x) * p.y;
  }
  return a;
}

bool Convex(const std::vector<cv::Point2f>& q) {
  int sign = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    const cv::Point2f a = q[(i + 1) % q.size()] - q[i];
    const cv::Point2f b = q[(i + 2) % q.size()] - q[(i + 1) % q.size()];
    const double z = static_cast<double>(a.x) * b.y - static_cast<double>(a.y) * b.x;
    const int s = z > 0 ? 1 : (z < 0 ? -1 : 0);
    if (s == 0) return false;
    if (sign == 0) sign = s;
    if (s != sign) return false;
  }
  return true;
}

}  // namespace

cv::Matx33d RandomViewHomography(cv::Size size, double difficulty, Rng& rng,
                                 const SequenceOptions& o) {
  LOWVIS_CHECK_ARG(size.width > 1 && size.height > 1, "size", "width and height > 1", size);
  LOWVIS_CHECK_ARG(difficulty >= 0 && difficulty <= 1, "difficulty", "in [0, 1]", difficulty);
  LOWVIS_CHECK_ARG(o.min_area_ratio > 0 && o.min_area_ratio < 1, "min_area_ratio", "in (0, 1)",
                   o.min_area_ratio);
  const double cx = 0.5 * (size.width - 1), cy = 0.5 * (size.height - 1);
  const float w = static_cast<float>(size.width - 1), h = static_cast<float>(size.height - 1);
  const std::vector<cv::Point2f> rect = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  const cv::Matx33d to_centre(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
  const cv::Matx33d from_centre(1, 0, cx, 0, 1, cy, 0, 0, 1);
  for (int attempt = 0;; ++attempt) {
    // Shrink the ranges after repeated failures so the loop always ends.
    const double d = difficulty * std::pow(0.8, attempt / 10);
    const double angle = rng.Uniform(-1, 1) * d * o.max_rotation_deg * kPi / 180.0;
    const double scale = std::pow(2.0, rng.Uniform(-1, 1) * d * o.max_log2_scale);
    const double px = rng.Uniform(-1, 1) * d * o.max_perspective / (0.5 * size.width);
    const double py = rng.Uniform(-1, 1) * d * o.max_perspective / (0.5 * size.height);
    const double tx = rng.Uniform(-1, 1) * d * o.max_translation * size.width;
    const double ty = rng.Uniform(-1, 1) * d * o.max_translation * size.height;
    const double c = std::cos(angle) * scale, s = std::sin(angle) * scale;
    const cv::Matx33d A(c, -s, tx, s, c, ty, 0, 0, 1);
    const cv::Matx33d P(1, 0, 0, 0, 1, 0, px, py, 1);
    cv::Matx33d H = from_centre * A * P * to_centre;
    H = H * (1.0 / H(2, 2));
    std::vector<cv::Point2f> warped;
    bool finite = true;
    for (const cv::Point2f& p : rect) {
      const cv::Vec3d v = H * cv::Vec3d(p.x, p.y, 1);
      if (v[2] <= 1e-6) finite = false;
      warped.emplace_back(static_cast<float>(v[0] / v[2]), static_cast<float>(v[1] / v[2]));
    }
    if (!finite || !Convex(warped)) continue;
    // Visible area: the warped quad clipped to the image.
    std::vector<cv::Point2f> clipped;
    const float inter = cv::intersectConvexConvex(warped, rect, clipped, true);
    if (inter < o.min_area_ratio * std::abs(Area2(rect)) * 0.5) continue;
    return H;
  }
}

void RandomPhotometricChange(cv::Mat* image, Rng& rng, const SequenceOptions& o) {
  LOWVIS_CHECK_ARG(image != nullptr && !image->empty() && image->depth() == CV_8U, "image",
                   "a non-empty 8-bit image", image == nullptr ? std::string("null") : TypeName(image->type()));
  const double gain = 1.0 + rng.Uniform(-o.max_gain_change, o.max_gain_change);
  const double bias = rng.Uniform(-o.max_bias, o.max_bias);
  const double gamma = std::pow(2.0, rng.Uniform(-o.max_log2_gamma, o.max_log2_gamma));
  const double noise = rng.Uniform(0, o.max_noise_sigma);
  const bool blur = rng.Uniform(0, 1) < 0.5;
  const double blur_sigma = rng.Uniform(0.3, std::max(0.3, o.max_blur_sigma));
  cv::Mat lut(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i) {
    const double v = 255.0 * std::pow(i / 255.0, gamma) * gain + bias;
    lut.at<uchar>(i) = cv::saturate_cast<uchar>(v);
  }
  cv::LUT(*image, lut, *image);
  if (blur && o.max_blur_sigma > 0) cv::GaussianBlur(*image, *image, cv::Size(0, 0), blur_sigma);
  if (noise > 0) AddGaussianNoise(image, noise, rng);
}

Sequence MakeSequence(const cv::Mat& reference, uint64_t seed, const SequenceOptions& o) {
  LOWVIS_CHECK_ARG(!reference.empty() && reference.depth() == CV_8U &&
                       (reference.channels() == 1 || reference.channels() == 3),
                   "reference", "a non-empty 8-bit image with 1 or 3 channels", TypeName(reference.type()));
  LOWVIS_CHECK_ARG(o.views >= 2, "views", ">= 2", o.views);
  CheckImageSize(reference.cols, reference.rows, "reference");
  Rng rng(seed);
  Sequence seq;
  seq.images.push_back(reference.clone());
  seq.H.push_back(cv::Matx33d::eye());
  for (int k = 1; k < o.views; ++k) {
    const double difficulty = static_cast<double>(k) / (o.views - 1);
    const cv::Matx33d H = RandomViewHomography(reference.size(), difficulty, rng, o);
    cv::Mat view = WarpImage(reference, H, reference.size());
    RandomPhotometricChange(&view, rng, o);
    seq.images.push_back(view);
    seq.H.push_back(H);
  }
  return seq;
}

void WriteSequence(const std::string& dir, const Sequence& seq, bool overwrite) {
  LOWVIS_CHECK_ARG(seq.images.size() == seq.H.size() && !seq.images.empty(), "sequence",
                   "as many homographies as images, at least one", seq.H.size());
  std::vector<std::string> files;
  for (size_t k = 0; k < seq.images.size(); ++k) {
    files.push_back((fs::path(dir) / (std::to_string(k + 1) + ".ppm")).string());
    if (k > 0) files.push_back((fs::path(dir) / ("H_1_" + std::to_string(k + 1))).string());
  }
  if (!overwrite) {
    for (const std::string& f : files) {
      if (fs::exists(f)) throw IoError(f, "exists (pass --force to replace it)");
    }
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw IoError(dir, "cannot create directory: " + ec.message());
  for (size_t k = 0; k < seq.images.size(); ++k) {
    const std::string img = (fs::path(dir) / (std::to_string(k + 1) + ".ppm")).string();
    bool ok = false;
    try {
      // Binary PPM holds 3 channels (HPatches images are colour).
      cv::Mat colour = seq.images[k];
      if (colour.channels() == 1) cv::cvtColor(colour, colour, cv::COLOR_GRAY2BGR);
      ok = cv::imwrite(img, colour);
    } catch (const cv::Exception& e) {
      throw IoError(img, std::string("cannot write image: ") + e.what());
    }
    if (!ok) throw IoError(img, "cannot write image");
    if (k == 0) continue;
    const std::string hp = (fs::path(dir) / ("H_1_" + std::to_string(k + 1))).string();
    std::ofstream out(hp);
    if (!out) throw IoError(hp, "cannot open for writing");
    char buf[64];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        std::snprintf(buf, sizeof(buf), "%.17g", seq.H[k](r, c));
        out << buf << (c < 2 ? " " : "\n");
      }
    }
    if (!out) throw IoError(hp, "write failed");
  }
}

}  // namespace lowvis
