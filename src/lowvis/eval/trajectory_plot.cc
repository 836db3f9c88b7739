#include "lowvis/eval/trajectory_plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/eval/plot.h"

namespace lowvis {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kGroundTruth(120, 120, 120);

// 1, 2 or 5 times a power of ten, about `ticks` steps over `range`.
double NiceStep(double range, int ticks) {
  const double raw = range / std::max(1, ticks);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / p;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
}

std::string Number(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", std::min(decimals, 6), std::abs(v) < step * 1e-9 ? 0.0 : v);
  return buf;
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45, int thickness = 1) {
  cv::putText(img, s, at, kFont, scale, kBlack, thickness, cv::LINE_AA);
}

int TextWidth(const std::string& s, double scale = 0.45) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

// The turbo colour map as 256 BGR entries.
std::array<cv::Vec3b, 256> ColourMap() {
  cv::Mat ramp(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(i) = static_cast<uint8_t>(i);
  cv::Mat colours;
  cv::applyColorMap(ramp, colours, cv::COLORMAP_TURBO);
  std::array<cv::Vec3b, 256> lut;
  for (int i = 0; i < 256; ++i) lut[static_cast<size_t>(i)] = colours.at<cv::Vec3b>(i);
  return lut;
}

cv::Scalar ColourOf(const std::array<cv::Vec3b, 256>& lut, double v, double lo, double hi) {
  const double f = hi > lo ? std::clamp((v - lo) / (hi - lo), 0.0, 1.0) : 0.5;
  const cv::Vec3b c = lut[static_cast<size_t>(std::lround(f * 255))];
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

}  // namespace

cv::Mat RenderTrajectoryTopView(const AteResult& ate, const std::string& title, int width, int height) {
  LOWVIS_CHECK_ARG(width >= 300, "width", ">= 300", width);
  LOWVIS_CHECK_ARG(height >= 200, "height", ">= 200", height);
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  char buf[256];
  if (ate.pairs == 0 || ate.aligned_est.size() != ate.pairs || ate.gt_positions.size() != ate.pairs) {
    Text(img, title, {15, 28}, 0.6, 1);
    Text(img, "no pose pairs", {width / 2 - 60, height / 2}, 0.6);
    return img;
  }
  std::snprintf(buf, sizeof(buf), "  (ATE RMSE %.2f cm, %zu pairs)", ate.rmse * 100, ate.pairs);
  Text(img, title + buf, {15, 28}, 0.55, 1);

  // The two axes of largest extent, in axis order.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (size_t k = 0; k < ate.pairs; ++k) {
    lo = lo.cwiseMin(ate.gt_positions[k]).cwiseMin(ate.aligned_est[k]);
    hi = hi.cwiseMax(ate.gt_positions[k]).cwiseMax(ate.aligned_est[k]);
  }
  const Eigen::Vector3d extent = hi - lo;
  int drop = 0;
  for (int a = 1; a < 3; ++a) {
    if (extent[a] < extent[drop]) drop = a;
  }
  const int ax = drop == 0 ? 1 : 0;
  const int ay = drop == 2 ? 1 : 2;
  const char* kAxisName[3] = {"x", "y", "z"};

  // Plot area with equal scale on both axes, centred.
  const int left = 70, right = 120, top = 50, bottom = 55;
  const int area_w = width - left - right, area_h = height - top - bottom;
  const double span_x = std::max(extent[ax], 1e-3) * 1.08;
  const double span_y = std::max(extent[ay], 1e-3) * 1.08;
  const double px_per_m = std::min(area_w / span_x, area_h / span_y);
  const double cx_m = 0.5 * (lo[ax] + hi[ax]), cy_m = 0.5 * (lo[ay] + hi[ay]);
  const double x0_m = cx_m - area_w / (2 * px_per_m), x1_m = cx_m + area_w / (2 * px_per_m);
  const double y0_m = cy_m - area_h / (2 * px_per_m), y1_m = cy_m + area_h / (2 * px_per_m);
  auto to_px = [&](const Eigen::Vector3d& p) {
    return cv::Point2d(left + (p[ax] - x0_m) * px_per_m, top + area_h - (p[ay] - y0_m) * px_per_m);
  };
  constexpr int kShift = 4;  // sub-pixel drawing
  auto fixed = [](const cv::Point2d& p) {
    return cv::Point(static_cast<int>(std::lround(p.x * (1 << kShift))),
                     static_cast<int>(std::lround(p.y * (1 << kShift))));
  };

  // Grid and ticks (metres).
  const double step = NiceStep(std::max(x1_m - x0_m, y1_m - y0_m), 8);
  for (double v = std::ceil(x0_m / step) * step; v <= x1_m; v += step) {
    const int x = static_cast<int>(std::lround(left + (v - x0_m) * px_per_m));
    cv::line(img, {x, top}, {x, top + area_h}, kGrid, 1);
    const std::string s = Number(v, step);
    Text(img, s, {x - TextWidth(s) / 2, top + area_h + 18});
  }
  for (double v = std::ceil(y0_m / step) * step; v <= y1_m; v += step) {
    const int y = static_cast<int>(std::lround(top + area_h - (v - y0_m) * px_per_m));
    cv::line(img, {left, y}, {left + area_w, y}, kGrid, 1);
    const std::string s = Number(v, step);
    Text(img, s, {left - 8 - TextWidth(s), y + 5});
  }
  cv::rectangle(img, {left, top}, {left + area_w, top + area_h}, kBlack, 1);
  const std::string xl = std::string(kAxisName[ax]) + " [m]";
  Text(img, xl, {left + area_w / 2 - TextWidth(xl) / 2, height - 12}, 0.5);
  Text(img, std::string(kAxisName[ay]) + " [m]", {8, top - 8}, 0.5);

  // Ground truth, then the estimate coloured by error.
  cv::Mat plot = img(cv::Rect(left, top, area_w, area_h));
  const cv::Point2d origin(left, top);
  std::vector<cv::Point> gt_line;
  for (const Eigen::Vector3d& p : ate.gt_positions) gt_line.push_back(fixed(to_px(p) - origin));
  cv::polylines(plot, gt_line, false, kGroundTruth, 2, cv::LINE_AA, kShift);
  const std::array<cv::Vec3b, 256> lut = ColourMap();
  const double e_lo = ate.min, e_hi = ate.max;
  for (size_t k = 0; k + 1 < ate.pairs; ++k) {
    const double e = 0.5 * (ate.errors[k] + ate.errors[k + 1]);
    cv::line(plot,
             fixed(to_px(ate.aligned_est[k]) - origin),
             fixed(to_px(ate.aligned_est[k + 1]) - origin),
             ColourOf(lut, e, e_lo, e_hi),
             2,
             cv::LINE_AA,
             kShift);
  }
  if (ate.pairs == 1) {
    cv::circle(plot,
               fixed(to_px(ate.aligned_est[0]) - origin),
               3 << kShift,
               ColourOf(lut, 0, 0, 0),
               -1,
               cv::LINE_AA,
               kShift);
  }
  cv::circle(plot, fixed(to_px(ate.gt_positions[0]) - origin), 6 << kShift, kBlack, 2, cv::LINE_AA, kShift);

  // Legend.
  const int lx = left + 10, ly = top + 10;
  cv::rectangle(img, {lx, ly}, {lx + 270, ly + 62}, cv::Scalar(255, 255, 255), -1);
  cv::rectangle(img, {lx, ly}, {lx + 270, ly + 62}, cv::Scalar(180, 180, 180), 1);
  cv::line(img, {lx + 8, ly + 15}, {lx + 38, ly + 15}, kGroundTruth, 2, cv::LINE_AA);
  Text(img, "ground truth", {lx + 46, ly + 20});
  for (int k = 0; k < 30; ++k) {
    cv::line(img, {lx + 8 + k, ly + 35}, {lx + 9 + k, ly + 35}, ColourOf(lut, k, 0, 29), 3);
  }
  Text(img, "estimate (aligned), by ATE", {lx + 46, ly + 40});
  cv::circle(img, {lx + 23, ly + 52}, 5, kBlack, 2, cv::LINE_AA);
  Text(img, "start", {lx + 46, ly + 57});

  // Colour bar (cm).
  const int bx = width - right + 25, bw = 18, by0 = top + 10, by1 = top + area_h - 10;
  for (int y = by0; y <= by1; ++y) {
    const double f = static_cast<double>(by1 - y) / std::max(1, by1 - by0);
    cv::line(img, {bx, y}, {bx + bw, y}, ColourOf(lut, f, 0, 1), 1);
  }
  cv::rectangle(img, {bx, by0}, {bx + bw, by1}, kBlack, 1);
  const double c_lo = e_lo * 100, c_hi = e_hi * 100;
  const double c_range = std::max(c_hi - c_lo, 1e-6);
  const double c_step = NiceStep(c_range, 5);
  for (double v = std::ceil(c_lo / c_step) * c_step; v <= c_hi + 1e-12; v += c_step) {
    const int y = static_cast<int>(std::lround(by1 - (v - c_lo) / c_range * (by1 - by0)));
    cv::line(img, {bx + bw, y}, {bx + bw + 4, y}, kBlack, 1);
    Text(img, Number(v, c_step), {bx + bw + 7, y + 5}, 0.42);
  }
  Text(img, "ATE [cm]", {bx - 10, by0 - 12}, 0.45);
  return img;
}

cv::Mat RenderErrorOverTime(const AteResult& ate,
                            const RpeResult& rpe,
                            const std::string& title,
                            const std::string& rpe_label,
                            int width,
                            int height) {
  double t0 = std::numeric_limits<double>::infinity();
  if (!ate.timestamps.empty())
    t0 = std::min(t0, *std::min_element(ate.timestamps.begin(), ate.timestamps.end()));
  if (!rpe.timestamps.empty())
    t0 = std::min(t0, *std::min_element(rpe.timestamps.begin(), rpe.timestamps.end()));
  if (!std::isfinite(t0)) t0 = 0;
  PlotSpec spec;
  spec.title = title;
  spec.x_label = "time [s]";
  spec.y_label = "error [cm]";
  spec.width = width;
  spec.height = height;
  spec.y_min = 0;
  spec.line_thickness = 1;  // dense per-pose series
  PlotSeries a{"ATE per pose", {}, {}};
  for (size_t k = 0; k < ate.timestamps.size() && k < ate.errors.size(); ++k) {
    a.x.push_back(ate.timestamps[k] - t0);
    a.y.push_back(ate.errors[k] * 100);
  }
  PlotSeries r{rpe_label, {}, {}};
  for (size_t k = 0; k < rpe.timestamps.size() && k < rpe.trans_errors.size(); ++k) {
    r.x.push_back(rpe.timestamps[k] - t0);
    r.y.push_back(rpe.trans_errors[k] * 100);
  }
  spec.series.push_back(std::move(a));
  spec.series.push_back(std::move(r));
  return RenderLinePlot(spec);
}

}  // namespace lowvis
