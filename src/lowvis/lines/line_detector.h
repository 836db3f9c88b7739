// The interface every line segment detector implements (ours and the baselines).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "lowvis/lines/segment.h"

namespace lowvis {

// Detects line segments in an image.
//
// Thread contract: an instance holds reusable working buffers, so a single
// instance must not be used from two threads at once. Instances share no
// state: detection is reentrant, and one instance per thread is safe.
class LineDetector {
 public:
  virtual ~LineDetector() = default;

  // Short name, as accepted by the CLI ("elsed", "lsd", ...).
  [[nodiscard]] virtual std::string Name() const = 0;

  // Detects segments in `image` (CV_8UC1, or CV_8UC3 BGR / CV_8UC4 BGRA which
  // are converted to gray) and writes them to `segments` (cleared first).
  // An empty image gives no segments. Other types throw std::invalid_argument.
  virtual void Detect(const cv::Mat& image, Segments* segments) = 0;

  // Convenience overload returning the segments.
  Segments Detect(const cv::Mat& image) {
    Segments s;
    Detect(image, &s);
    return s;
  }
};

}  // namespace lowvis
