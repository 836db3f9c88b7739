// OpenCV line segment detectors behind lowvis's LineDetector interface, for
// comparisons only (benchmarks, evaluations, tests). They need opencv_contrib
// (ximgproc, line_descriptor), which is why they live outside lowvis_lines.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "lowvis/lines/line_detector.h"

namespace lowvis {

// OpenCV's LSD (cv::createLineSegmentDetector, LSD_REFINE_STD, defaults).
// Endpoints are converted to lowvis's pixel-centre convention (+0.125 px).
std::unique_ptr<LineDetector> CreateOpenCvLsd();

// ximgproc's FastLineDetector (FLD) with its defaults.
std::unique_ptr<LineDetector> CreateOpenCvFld();

// ximgproc's EdgeDrawing (EDLines) with its default parameters.
std::unique_ptr<LineDetector> CreateOpenCvEdLines();

// line_descriptor's EDLines (BinaryDescriptor::detect, one octave).
std::unique_ptr<LineDetector> CreateOpenCvEdLinesLd();

// The names accepted by CreateLineDetector, ours first: elsed, elsed-nj, lsd,
// fld, edlines, edlines-ld.
std::vector<std::string> LineDetectorNames();

// Creates a detector by name with default options; throws std::invalid_argument
// listing the valid names for an unknown one.
std::unique_ptr<LineDetector> CreateLineDetector(const std::string& name);

}  // namespace lowvis
