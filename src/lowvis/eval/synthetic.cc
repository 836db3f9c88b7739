#include "lowvis/eval/synthetic.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"

namespace lowvis {
namespace {

constexpr int kSuper = 4;  // supersampling factor per axis

// Canvas coordinates of image point (x, y): image pixel (i, j) covers canvas
// samples kSuper*i .. kSuper*i + kSuper-1, whose centre is kSuper*i + (kSuper-1)/2,
// and canvas sample centres are at integer coordinates.
cv::Point2d ToCanvas(double x, double y) {
  const double offset = 0.5 * (kSuper - 1);
  return cv::Point2d(kSuper * x + offset, kSuper * y + offset);
}

// Sets to 255 every canvas sample whose centre lies inside the polygon
// (even-odd rule; half-open in x and y so that abutting polygons share no
// sample and an edge through a pixel centre covers half of that pixel).
void FillSamples(const std::vector<cv::Point2d>& poly, cv::Mat* canvas) {
  const size_t n = poly.size();
  double ymin = poly[0].y, ymax = poly[0].y;
  for (const cv::Point2d& p : poly) {
    ymin = std::min(ymin, p.y);
    ymax = std::max(ymax, p.y);
  }
  if (!(ymax > 0) || ymin >= canvas->rows) return;  // also keeps the casts in range
  const int r0 = static_cast<int>(std::max(0.0, std::ceil(ymin)));
  const int r1 = static_cast<int>(std::min(canvas->rows - 1.0, std::ceil(ymax) - 1));
  std::vector<double> xs;
  for (int r = r0; r <= r1; ++r) {
    const double y = r;
    xs.clear();
    for (size_t i = 0; i < n; ++i) {
      const cv::Point2d& a = poly[i];
      const cv::Point2d& b = poly[(i + 1) % n];
      if ((a.y <= y && y < b.y) || (b.y <= y && y < a.y)) {
        xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
      }
    }
    std::sort(xs.begin(), xs.end());
    uint8_t* row = canvas->ptr<uint8_t>(r);
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      const double c0 = std::clamp(std::ceil(xs[k]), 0.0, static_cast<double>(canvas->cols));
      const double c1 = std::clamp(std::ceil(xs[k + 1]), 0.0, static_cast<double>(canvas->cols));
      for (int c = static_cast<int>(c0); c < static_cast<int>(c1); ++c) row[c] = 255;
    }
  }
}

cv::Mat NewCanvas(const cv::Mat& image) {
  CheckImageSize(int64_t{image.cols} * kSuper, int64_t{image.rows} * kSuper, "image");
  return cv::Mat::zeros(image.rows * kSuper, image.cols * kSuper, CV_8UC1);
}

// Blends `value` into *image with the area coverage of the canvas.
void BlendCoverage(const cv::Mat& canvas, uint8_t value, cv::Mat* image) {
  cv::Mat canvas_f, coverage;
  canvas.convertTo(canvas_f, CV_32F, 1.0 / 255.0);
  cv::resize(canvas_f, coverage, image->size(), 0, 0, cv::INTER_AREA);
  for (int r = 0; r < image->rows; ++r) {
    uint8_t* out = image->ptr<uint8_t>(r);
    const float* c = coverage.ptr<float>(r);
    for (int x = 0; x < image->cols; ++x) {
      const float a = std::clamp(c[x], 0.0f, 1.0f);
      out[x] = cv::saturate_cast<uint8_t>(out[x] * (1.0f - a) + value * a);
    }
  }
}

void CheckTarget(const cv::Mat* image) {
  LOWVIS_CHECK_ARG(image != nullptr, "image", "a non-null pointer", "nullptr");
  CheckGray8(*image, "image");
}

cv::Mat Filled(cv::Size size, uint8_t value) {
  CheckImageSize(size.width, size.height, "size");
  return cv::Mat(size, CV_8UC1, cv::Scalar(value));
}

// Twice the signed area of the quad; with `convex` set if all turns agree.
double QuadArea2(const std::vector<cv::Point2f>& q, bool* convex) {
  double area = 0;
  int positive = 0, negative = 0;
  for (int i = 0; i < 4; ++i) {
    const cv::Point2f& a = q[i];
    const cv::Point2f& b = q[(i + 1) % 4];
    const cv::Point2f& c = q[(i + 2) % 4];
    area += double{a.x} * b.y - double{b.x} * a.y;
    const double turn = double{b.x - a.x} * (c.y - b.y) - double{b.y - a.y} * (c.x - b.x);
    if (turn > 0) ++positive;
    if (turn < 0) ++negative;
  }
  *convex = positive == 4 || negative == 4;
  return area;
}

}  // namespace

void DrawSegments(cv::Mat* image, const std::vector<Segment>& segs, uint8_t value,
                  double thickness_px) {
  CheckTarget(image);
  LOWVIS_CHECK_ARG(thickness_px > 0 && std::isfinite(thickness_px), "thickness_px",
                   "a finite value > 0", thickness_px);
  if (image->empty() || segs.empty()) return;
  cv::Mat canvas = NewCanvas(*image);
  const double half = 0.5 * thickness_px;
  for (const Segment& s : segs) {
    const double x0 = s.x0, y0 = s.y0, x1 = s.x1, y1 = s.y1;
    if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) {
      ThrowBadArgument("segs", "finite coordinates", "a non-finite segment");
    }
    const double length = std::hypot(x1 - x0, y1 - y0);
    if (length < 1e-6) continue;
    const double nx = -(y1 - y0) / length * half;
    const double ny = (x1 - x0) / length * half;
    FillSamples({ToCanvas(x0 + nx, y0 + ny), ToCanvas(x1 + nx, y1 + ny),
                 ToCanvas(x1 - nx, y1 - ny), ToCanvas(x0 - nx, y0 - ny)},
                &canvas);
  }
  BlendCoverage(canvas, value, image);
}

cv::Mat RenderSegments(cv::Size size, const std::vector<Segment>& segs, uint8_t background,
                       uint8_t foreground, double thickness_px) {
  cv::Mat image = Filled(size, background);
  DrawSegments(&image, segs, foreground, thickness_px);
  return image;
}

void DrawPolygons(cv::Mat* image, const std::vector<std::vector<cv::Point2d>>& polygons,
                  uint8_t value) {
  CheckTarget(image);
  if (image->empty() || polygons.empty()) return;
  cv::Mat canvas = NewCanvas(*image);
  std::vector<cv::Point2d> pts;
  for (const std::vector<cv::Point2d>& polygon : polygons) {
    pts.clear();
    for (const cv::Point2d& p : polygon) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
        ThrowBadArgument("polygons", "finite vertices", p);
      }
      pts.push_back(ToCanvas(p.x, p.y));
    }
    if (pts.size() >= 3) FillSamples(pts, &canvas);  // union over polygons
  }
  BlendCoverage(canvas, value, image);
}

cv::Mat RenderPolygon(cv::Size size, const std::vector<cv::Point2d>& polygon,
                      uint8_t background, uint8_t foreground) {
  cv::Mat image = Filled(size, background);
  DrawPolygons(&image, {polygon}, foreground);
  return image;
}

cv::Mat RenderRectangles(cv::Size size, const std::vector<cv::Rect2d>& rects,
                         uint8_t background, uint8_t foreground) {
  std::vector<std::vector<cv::Point2d>> polygons;
  for (const cv::Rect2d& r : rects) {
    polygons.push_back({r.tl(), cv::Point2d(r.x + r.width, r.y), r.br(),
                        cv::Point2d(r.x, r.y + r.height)});
  }
  cv::Mat image = Filled(size, background);
  DrawPolygons(&image, polygons, foreground);
  return image;
}

void AddGaussianNoise(cv::Mat* image, double sigma, Rng& rng) {
  LOWVIS_CHECK_ARG(image != nullptr, "image", "a non-null pointer", "nullptr");
  LOWVIS_CHECK_ARG(image->depth() == CV_8U || image->depth() == CV_32F, "image",
                   "a CV_8U or CV_32F image", TypeName(image->type()));
  LOWVIS_CHECK_ARG(sigma >= 0 && std::isfinite(sigma), "sigma", "a finite value >= 0", sigma);
  if (sigma == 0 || image->empty()) return;
  std::normal_distribution<double> noise(0.0, sigma);
  const int n = image->cols * image->channels();
  for (int r = 0; r < image->rows; ++r) {
    if (image->depth() == CV_8U) {
      uint8_t* p = image->ptr<uint8_t>(r);
      for (int i = 0; i < n; ++i) p[i] = cv::saturate_cast<uint8_t>(p[i] + noise(rng.engine()));
    } else {
      float* p = image->ptr<float>(r);
      for (int i = 0; i < n; ++i) p[i] = static_cast<float>(p[i] + noise(rng.engine()));
    }
  }
}

cv::Matx33d RandomHomography(cv::Size size, Rng& rng, double max_corner_shift_fraction) {
  LOWVIS_CHECK_ARG(size.width > 1 && size.height > 1, "size", "width and height > 1", size);
  LOWVIS_CHECK_ARG(max_corner_shift_fraction >= 0 && max_corner_shift_fraction <= 0.3,
                   "max_corner_shift_fraction", "a value in [0, 0.3]",
                   max_corner_shift_fraction);
  const float w = static_cast<float>(size.width - 1);
  const float h = static_cast<float>(size.height - 1);
  const std::vector<cv::Point2f> src = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  bool convex = false;
  const double src_area = QuadArea2(src, &convex);
  const cv::Point2d centre(0.5 * w, 0.5 * h);
  const double f = max_corner_shift_fraction;
  for (int attempt = 0;; ++attempt) {
    // Halve the perturbation every 20 failed draws (never needed in practice).
    const double scale = std::pow(0.5, attempt / 20);
    const double angle = scale * rng.Uniform(-0.5 * f, 0.5 * f);
    const double c = std::cos(angle), s = std::sin(angle);
    std::vector<cv::Point2f> dst;
    for (const cv::Point2f& p : src) {
      const double x = p.x - centre.x, y = p.y - centre.y;
      const double dx = scale * rng.Uniform(-f, f) * w;
      const double dy = scale * rng.Uniform(-f, f) * h;
      dst.emplace_back(static_cast<float>(centre.x + c * x - s * y + dx),
                       static_cast<float>(centre.y + s * x + c * y + dy));
    }
    const double ratio = QuadArea2(dst, &convex) / src_area;
    if (!convex || ratio < 0.5 || ratio > 2.0) continue;
    const cv::Mat m = cv::getPerspectiveTransform(src, dst);
    cv::Mat m64;
    m.convertTo(m64, CV_64F);
    const cv::Matx33d H(m64.ptr<double>());
    return H * (1.0 / H(2, 2));
  }
}

cv::Mat WarpImage(const cv::Mat& image, const cv::Matx33d& H, cv::Size out,
                  bool replicate_border) {
  LOWVIS_CHECK_ARG(!image.empty(), "image", "a non-empty image", "an empty image");
  CheckImageSize(out.width, out.height, "out");
  cv::Mat result;
  cv::warpPerspective(image, result, cv::Mat(H), out, cv::INTER_LINEAR,
                      replicate_border ? cv::BORDER_REPLICATE : cv::BORDER_CONSTANT,
                      cv::Scalar::all(0));
  return result;
}

}  // namespace lowvis
