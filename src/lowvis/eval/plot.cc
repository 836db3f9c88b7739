#include "lowvis/eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {

// A "nice" step (1, 2 or 5 times a power of ten) giving about `ticks` ticks.
double NiceStep(double range, int ticks) {
  const double raw = range / std::max(1, ticks - 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / p;
  const double nice = f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10;
  return nice * p;
}

std::string TickText(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", std::min(decimals, 10), std::abs(v) < step * 1e-9 ? 0.0 : v);
  return buf;
}

void AutoRange(const PlotSpec& spec, bool is_x, double* lo, double* hi) {
  double mn = std::numeric_limits<double>::infinity(), mx = -mn;
  for (const PlotSeries& s : spec.series) {
    const std::vector<double>& v = is_x ? s.x : s.y;
    for (double d : v) {
      if (std::isfinite(d)) {
        mn = std::min(mn, d);
        mx = std::max(mx, d);
      }
    }
  }
  if (!std::isfinite(mn)) {
    mn = 0;
    mx = 1;
  }
  if (mx == mn) {
    mn -= 0.5;
    mx += 0.5;
  }
  const double pad = 0.03 * (mx - mn);
  if (std::isnan(*lo)) *lo = mn - pad;
  if (std::isnan(*hi)) *hi = mx + pad;
}

}  // namespace

cv::Scalar PlotColour(int i) {
  // Tableau 20 (the ten hues, then their light variants), as BGR.
  static const cv::Scalar kColours[20] = {
      {180, 119, 31},  {14, 127, 255},  {44, 160, 44},   {40, 39, 214},   {189, 103, 148},
      {75, 86, 140},   {194, 119, 227}, {127, 127, 127}, {34, 189, 188},  {207, 190, 23},
      {232, 199, 174}, {120, 187, 255}, {138, 223, 152}, {150, 152, 255}, {213, 176, 197},
      {148, 156, 196}, {210, 182, 247}, {199, 199, 199}, {141, 219, 219}, {229, 218, 158}};
  return kColours[((i % 20) + 20) % 20];
}

cv::Mat RenderLinePlot(const PlotSpec& spec) {
  LOWVIS_CHECK_ARG(spec.width >= 200 && spec.width <= 10000, "spec.width", "in [200, 10000]",
                   spec.width);
  LOWVIS_CHECK_ARG(spec.height >= 150 && spec.height <= 10000, "spec.height", "in [150, 10000]",
                   spec.height);
  LOWVIS_CHECK_ARG(spec.ticks >= 2 && spec.ticks <= 50, "spec.ticks", "in [2, 50]", spec.ticks);
  LOWVIS_CHECK_ARG(spec.line_thickness >= 1 && spec.line_thickness <= 20, "spec.line_thickness",
                   "in [1, 20]", spec.line_thickness);
  for (const PlotSeries& s : spec.series) {
    LOWVIS_CHECK_ARG(s.x.size() == s.y.size(), "series '" + s.name + "'",
                     "as many x as y values",
                     std::to_string(s.x.size()) + " x, " + std::to_string(s.y.size()) + " y");
  }
  double x0 = spec.x_min, x1 = spec.x_max, y0 = spec.y_min, y1 = spec.y_max;
  AutoRange(spec, true, &x0, &x1);
  AutoRange(spec, false, &y0, &y1);
  LOWVIS_CHECK_ARG(x1 > x0 && std::isfinite(x0) && std::isfinite(x1), "x range",
                   "finite with x_min < x_max", std::to_string(x0) + ".." + std::to_string(x1));
  LOWVIS_CHECK_ARG(y1 > y0 && std::isfinite(y0) && std::isfinite(y1), "y range",
                   "finite with y_min < y_max", std::to_string(y0) + ".." + std::to_string(y1));

  cv::Mat img(spec.height, spec.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double fs = 0.45;
  const cv::Scalar black(0, 0, 0), grey(225, 225, 225), dark(90, 90, 90);
  const int left = 70, right = 20, top = spec.title.empty() ? 20 : 40, bottom = 55;
  const cv::Rect area(left, top, spec.width - left - right, spec.height - top - bottom);
  auto px = [&](double x) { return area.x + (x - x0) / (x1 - x0) * area.width; };
  auto py = [&](double y) { return area.y + area.height - (y - y0) / (y1 - y0) * area.height; };
  constexpr int kShift = 4;
  auto fixed = [](double x, double y) {
    return cv::Point(cvRound(x * (1 << kShift)), cvRound(y * (1 << kShift)));
  };

  // Ticks, grid and tick labels.
  for (int axis = 0; axis < 2; ++axis) {
    const double lo = axis == 0 ? x0 : y0, hi = axis == 0 ? x1 : y1;
    const double step = NiceStep(hi - lo, spec.ticks);
    for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) {
      const std::string text = TickText(v, step);
      int base = 0;
      const cv::Size ts = cv::getTextSize(text, font, fs, 1, &base);
      if (axis == 0) {
        const int x = cvRound(px(v));
        if (spec.grid) cv::line(img, {x, area.y}, {x, area.y + area.height}, grey, 1);
        cv::line(img, {x, area.y + area.height}, {x, area.y + area.height + 5}, black, 1);
        cv::putText(img, text, {x - ts.width / 2, area.y + area.height + 8 + ts.height}, font, fs,
                    black, 1, cv::LINE_AA);
      } else {
        const int y = cvRound(py(v));
        if (spec.grid) cv::line(img, {area.x, y}, {area.x + area.width, y}, grey, 1);
        cv::line(img, {area.x - 5, y}, {area.x, y}, black, 1);
        cv::putText(img, text, {area.x - 8 - ts.width, y + ts.height / 2}, font, fs, black, 1,
                    cv::LINE_AA);
      }
    }
  }
  cv::rectangle(img, area, black, 1);

  // Curves, clipped to the plot area.
  cv::Mat plot = img(area);
  for (size_t si = 0; si < spec.series.size(); ++si) {
    const PlotSeries& s = spec.series[si];
    const cv::Scalar colour = PlotColour(static_cast<int>(si));
    bool have_prev = false;
    cv::Point prev;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        have_prev = false;
        continue;
      }
      const double cx = std::clamp(px(s.x[i]) - area.x, -1e5, 1e5);
      const double cy = std::clamp(py(s.y[i]) - area.y, -1e5, 1e5);
      const cv::Point p = fixed(cx, cy);
      if (have_prev) {
        cv::line(plot, prev, p, colour, spec.line_thickness, cv::LINE_AA, kShift);
      } else if (s.x.size() == 1) {
        cv::circle(plot, p, 3 << kShift, colour, cv::FILLED, cv::LINE_AA, kShift);
      }
      prev = p;
      have_prev = true;
    }
  }

  // Title and axis labels.
  if (!spec.title.empty()) {
    const cv::Size ts = cv::getTextSize(spec.title, font, 0.6, 1, nullptr);
    cv::putText(img, spec.title, {(spec.width - ts.width) / 2, 26}, font, 0.6, black, 1,
                cv::LINE_AA);
  }
  if (!spec.x_label.empty()) {
    const cv::Size ts = cv::getTextSize(spec.x_label, font, 0.5, 1, nullptr);
    cv::putText(img, spec.x_label, {area.x + (area.width - ts.width) / 2, spec.height - 10}, font,
                0.5, dark, 1, cv::LINE_AA);
  }
  if (!spec.y_label.empty()) {
    // Rendered horizontally into a strip, then rotated 90 degrees.
    int base = 0;
    const cv::Size ts = cv::getTextSize(spec.y_label, font, 0.5, 1, &base);
    cv::Mat strip(ts.height + base + 4, ts.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(strip, spec.y_label, {2, ts.height + 1}, font, 0.5, dark, 1, cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int y = std::max(0, area.y + (area.height - rotated.rows) / 2);
    const int h = std::min(rotated.rows, img.rows - y);
    if (h > 0 && rotated.cols <= img.cols) rotated.rowRange(0, h).copyTo(img(cv::Rect(4, y, rotated.cols, h)));
  }

  // Legend.
  if (spec.legend) {
    int rows = 0, text_w = 0;
    for (const PlotSeries& s : spec.series) {
      if (s.name.empty()) continue;
      ++rows;
      text_w = std::max(text_w, cv::getTextSize(s.name, font, fs, 1, nullptr).width);
    }
    if (rows > 0) {
      const int row_h = 20, w = text_w + 50, h = rows * row_h + 8;
      const cv::Rect box(area.x + area.width - w - 8, area.y + area.height - h - 8, w, h);
      if (box.x >= 0 && box.y >= 0) {
        cv::rectangle(img, box, cv::Scalar(255, 255, 255), cv::FILLED);
        cv::rectangle(img, box, dark, 1);
        int r = 0;
        for (size_t si = 0; si < spec.series.size(); ++si) {
          if (spec.series[si].name.empty()) continue;
          const int y = box.y + 4 + r * row_h + row_h / 2;
          cv::line(img, {box.x + 6, y}, {box.x + 34, y}, PlotColour(static_cast<int>(si)),
                   spec.line_thickness, cv::LINE_AA);
          cv::putText(img, spec.series[si].name, {box.x + 40, y + 5}, font, fs, black, 1,
                      cv::LINE_AA);
          ++r;
        }
      }
    }
  }
  return img;
}

void WritePlotPng(const std::string& path, const PlotSpec& spec) {
  const cv::Mat img = RenderLinePlot(spec);
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw IoError(path, std::string("cannot write plot: ") + e.what());
  }
  if (!ok) throw IoError(path, "cannot write plot");
}

}  // namespace lowvis
