// A small line-plot writer for evaluation curves (horizon-error CDFs, MMA,
// precision-recall, ...), drawn with OpenCV: several named series of (x, y)
// points, axis labels, ticks with round values, a title, a legend and a fixed
// colour cycle. No other plotting dependency.
//
// Example:
//   PlotSpec spec;
//   spec.title = "Horizon error CDF";
//   spec.x_label = "horizon error";
//   spec.y_label = "fraction of images";
//   spec.series.push_back({"ELSED+FSG", xs, ys});
//   spec.x_min = 0; spec.x_max = 0.25; spec.y_min = 0; spec.y_max = 1;
//   WritePlotPng("cdf.png", spec);
//
// Thread contract: pure functions of their arguments, reentrant.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// One curve: points (x[i], y[i]) joined in order by straight lines. Non-finite
// points break the curve. x and y must have the same size.
struct PlotSeries {
  std::string name;       // legend entry (series with an empty name are not listed)
  std::vector<double> x;  // abscissae
  std::vector<double> y;  // ordinates
};

// What to draw. Axis ranges left as NaN are taken from the finite data (with a
// little padding; a constant range is widened by 1).
struct PlotSpec {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotSeries> series;
  double x_min = std::numeric_limits<double>::quiet_NaN();
  double x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN();
  double y_max = std::numeric_limits<double>::quiet_NaN();
  int width = 800;           // image width in pixels (>= 200)
  int height = 600;          // image height in pixels (>= 150)
  int ticks = 6;             // approximate number of ticks per axis (round values, >= 2)
  int line_thickness = 2;    // curve thickness in pixels
  bool grid = true;          // light grid lines at the ticks
  bool legend = true;        // legend box in the lower-right corner of the plot area
};

// The colour of series i (BGR), a fixed cycle of 20 colours (Tableau 20: ten
// hues, then their light variants).
cv::Scalar PlotColour(int i);

// Renders the plot as a CV_8UC3 (BGR) image of spec.width x spec.height on a
// white background. Throws std::invalid_argument for a bad size, tick count,
// inverted range or a series whose x and y sizes differ.
cv::Mat RenderLinePlot(const PlotSpec& spec);

// Renders the plot and writes it as PNG to `path` (replacing an existing file;
// callers that must not overwrite check first). Throws IoError on failure.
void WritePlotPng(const std::string& path, const PlotSpec& spec);

}  // namespace lowvis
