#include "lowvis/features/keypoint_detector.h"

#include <algorithm>

#include <opencv2/features2d.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/features/orb_detector.h"

namespace lowvis {
namespace {

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s = "one of ";
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

// OpenCV's detectors with default parameters. A fresh OpenCV object per call
// keeps Detect reentrant (BRISK's is shared: its detect is read-only).
class OpenCvDetector : public KeypointDetector {
 public:
  OpenCvDetector(std::string name, int max_features)
      : name_(std::move(name)), max_features_(max_features) {
    // BRISK builds its sampling tables at construction (~100 ms): built once;
    // its detect only reads them.
    if (name_ == "brisk") brisk_ = cv::BRISK::create();
  }
  std::string Name() const override { return name_; }
  void Detect(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints) const override {
    LOWVIS_CHECK_ARG(keypoints != nullptr, "keypoints", "a non-null pointer", "nullptr");
    keypoints->clear();
    if (image.empty()) return;
    const cv::Mat gray = ToGray8(image, "image");
    // BRISK's scale pyramid (8 layers, halving) asserts on images below
    // about 32 px: such images have no BRISK keypoints.
    if (name_ == "brisk" && std::min(gray.cols, gray.rows) < 32) return;
    cv::Ptr<cv::Feature2D> f;
    if (name_ == "opencv-orb") {
      f = cv::ORB::create(max_features_);
    } else if (name_ == "sift") {
      f = cv::SIFT::create(max_features_);
    } else if (name_ == "brisk") {
      f = brisk_;
    } else if (name_ == "akaze") {
      f = cv::AKAZE::create();
    } else if (name_ == "kaze") {
      f = cv::KAZE::create();
    } else {
      f = cv::FastFeatureDetector::create(20, true);
    }
    f->detect(gray, *keypoints);
    cv::KeyPointsFilter::retainBest(*keypoints, max_features_);
    // retainBest may keep ties beyond the limit.
    if (keypoints->size() > static_cast<size_t>(max_features_)) {
      keypoints->resize(static_cast<size_t>(max_features_));
    }
  }

 private:
  std::string name_;
  int max_features_;
  cv::Ptr<cv::Feature2D> brisk_;
};

}  // namespace

std::vector<std::string> KeypointDetectorNames() {
  return {"orb", "orb-grid", "opencv-orb", "sift", "brisk", "akaze", "kaze", "fast"};
}

double DefaultPatchScale(const std::string& detector) {
  if (detector == "orb" || detector == "orb-grid" || detector == "opencv-orb") return 1.0;
  if (detector == "fast" || detector == "brisk" || detector == "akaze") return 5.0;
  if (detector == "kaze") return 6.25;
  if (detector == "sift") return 6.75;
  ThrowBadArgument("detector", JoinNames(KeypointDetectorNames()), detector);
}

std::unique_ptr<KeypointDetector> CreateKeypointDetector(const std::string& name,
                                                         int max_features) {
  LOWVIS_CHECK_ARG(max_features >= 1 && max_features <= (1 << 24), "max_features",
                   "1..16777216", max_features);
  if (name == "orb") return std::make_unique<OrbDetector>(OrbDefaultOptions(max_features));
  if (name == "orb-grid") return std::make_unique<OrbDetector>(OrbGridOptions(max_features));
  const std::vector<std::string> names = KeypointDetectorNames();
  for (const std::string& n : names) {
    if (n == name) return std::make_unique<OpenCvDetector>(name, max_features);
  }
  ThrowBadArgument("detector", JoinNames(names), name);
}

}  // namespace lowvis
