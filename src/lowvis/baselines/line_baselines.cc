#include "lowvis/baselines/line_baselines.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/line_descriptor.hpp>
#include <opencv2/ximgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/lines/elsed.h"

namespace lowvis {
namespace {

// Converts OpenCV Vec4f lines to segments, scored by length (these detectors
// expose no comparable confidence), applying a coordinate offset.
void FromVec4f(const std::vector<cv::Vec4f>& lines, float offset, Segments* segments) {
  segments->clear();
  segments->reserve(lines.size());
  for (const cv::Vec4f& l : lines) {
    Segment s{l[0] + offset, l[1] + offset, l[2] + offset, l[3] + offset, 0.f};
    s.score = s.Length();
    segments->push_back(s);
  }
}

class LsdDetector : public LineDetector {
 public:
  LsdDetector() : lsd_(cv::createLineSegmentDetector(cv::LSD_REFINE_STD, kScale)) {}
  std::string Name() const override { return "lsd"; }
  void Detect(const cv::Mat& image, Segments* segments) override {
    segments->clear();
    const cv::Mat gray = ToGray8(image, "image");
    if (gray.cols < 2 || gray.rows < 2) return;
    lines_.clear();
    lsd_->detect(gray, lines_);
    // OpenCV's LSD adds 0.5 to the indices of its 2x2 gradients (pixel centres
    // of the image it analyses) and then divides by its scale, ignoring that
    // resize() maps pixel centres as x_src = (x_dst + 0.5) / scale - 0.5. Its
    // output is therefore x_src - (0.5 / scale - 0.5): -0.125 px at the default
    // scale 0.8 (measured on synthetic step edges: -0.05 to -0.18 px).
    FromVec4f(lines_, 0.5f / kScale - 0.5f, segments);
  }

 private:
  static constexpr float kScale = 0.8f;  // OpenCV's default LSD scale
  cv::Ptr<cv::LineSegmentDetector> lsd_;
  std::vector<cv::Vec4f> lines_;
};

class FldDetector : public LineDetector {
 public:
  FldDetector() : fld_(cv::ximgproc::createFastLineDetector()) {}
  std::string Name() const override { return "fld"; }
  void Detect(const cv::Mat& image, Segments* segments) override {
    segments->clear();
    const cv::Mat gray = ToGray8(image, "image");
    // ximgproc's FLD throws (cv::Exception, a bad Mat range) when a side is 3-5 px.
    if (gray.cols < 6 || gray.rows < 6) return;
    lines_.clear();
    fld_->detect(gray, lines_);
    FromVec4f(lines_, 0.f, segments);
  }

 private:
  cv::Ptr<cv::ximgproc::FastLineDetector> fld_;
  std::vector<cv::Vec4f> lines_;
};

class EdLinesDetector : public LineDetector {
 public:
  EdLinesDetector() : ed_(cv::ximgproc::createEdgeDrawing()) {}
  std::string Name() const override { return "edlines"; }
  void Detect(const cv::Mat& image, Segments* segments) override {
    segments->clear();
    const cv::Mat gray = ToGray8(image, "image");
    if (gray.cols < 3 || gray.rows < 3) return;
    lines_.clear();
    ed_->detectEdges(gray);
    ed_->detectLines(lines_);
    FromVec4f(lines_, 0.f, segments);
  }

 private:
  cv::Ptr<cv::ximgproc::EdgeDrawing> ed_;
  std::vector<cv::Vec4f> lines_;
};

class EdLinesLdDetector : public LineDetector {
 public:
  EdLinesLdDetector() {
    cv::line_descriptor::BinaryDescriptor::Params params;
    params.numOfOctave_ = 1;
    bd_ = cv::line_descriptor::BinaryDescriptor::createBinaryDescriptor(params);
  }
  std::string Name() const override { return "edlines-ld"; }
  void Detect(const cv::Mat& image, Segments* segments) override {
    segments->clear();
    const cv::Mat gray = ToGray8(image, "image");
    // line_descriptor's EDLines needs room for its 15x15 blur and pyramid.
    if (gray.cols < 16 || gray.rows < 16) return;
    keylines_.clear();
    bd_->detect(gray, keylines_);
    segments->reserve(keylines_.size());
    for (const auto& k : keylines_) {
      if (k.octave != 0) continue;
      Segment s{k.startPointX, k.startPointY, k.endPointX, k.endPointY, 0.f};
      s.score = s.Length();
      segments->push_back(s);
    }
  }

 private:
  cv::Ptr<cv::line_descriptor::BinaryDescriptor> bd_;
  std::vector<cv::line_descriptor::KeyLine> keylines_;
};

}  // namespace

std::unique_ptr<LineDetector> CreateOpenCvLsd() { return std::make_unique<LsdDetector>(); }
std::unique_ptr<LineDetector> CreateOpenCvFld() { return std::make_unique<FldDetector>(); }
std::unique_ptr<LineDetector> CreateOpenCvEdLines() { return std::make_unique<EdLinesDetector>(); }
std::unique_ptr<LineDetector> CreateOpenCvEdLinesLd() { return std::make_unique<EdLinesLdDetector>(); }

std::vector<std::string> LineDetectorNames() {
  return {"elsed", "elsed-nj", "lsd", "fld", "edlines", "edlines-ld"};
}

std::unique_ptr<LineDetector> CreateLineDetector(const std::string& name) {
  if (name == "elsed") return CreateElsed(ElsedOptions());
  if (name == "elsed-nj") return CreateElsed(ElsedNoJumpsOptions());
  if (name == "lsd") return CreateOpenCvLsd();
  if (name == "fld") return CreateOpenCvFld();
  if (name == "edlines") return CreateOpenCvEdLines();
  if (name == "edlines-ld") return CreateOpenCvEdLinesLd();
  std::string valid;
  for (const auto& n : LineDetectorNames()) valid += (valid.empty() ? "" : "|") + n;
  ThrowBadArgument("detector", "one of " + valid, name);
}

}  // namespace lowvis
