// Keypoint detectors behind one interface: our ORB-style pyramid detector
// ("orb"), its grid/quadtree variant for SLAM ("orb-grid"), and adapters for
// OpenCV's detectors. Keypoints are cv::KeyPoint with OpenCV's conventions:
// pt in pixels (pixel centres at integer coordinates), size = diameter of the
// meaningful neighbourhood in pixels, angle in degrees in [0, 360) measured
// in image coordinates (x right, y down) or -1 when not computed, octave =
// pyramid level (detector-specific encoding for the OpenCV adapters).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// The default patch scale of a detector (METHODS.md §1.4): a patch-based
// descriptor samples a window of about DefaultPatchScale(detector) * kp.size
// pixels around each keypoint. "orb", "orb-grid", "opencv-orb": 1.0; "fast",
// "brisk", "akaze": 5.0; "kaze": 6.25; "sift": 6.75. Throws
// std::invalid_argument for an unknown name.
double DefaultPatchScale(const std::string& detector);

class KeypointDetector {
 public:
  virtual ~KeypointDetector() = default;
  // The registry name ("orb", "orb-grid", "sift", ...).
  virtual std::string Name() const = 0;
  // Detects keypoints of an 8-bit gray, BGR or BGRA image (any ROI). An empty
  // image gives no keypoints; other types throw std::invalid_argument.
  // Reentrant: concurrent calls on one detector are safe.
  virtual void Detect(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints) const = 0;
  // The default patch scale of this detector's keypoints (DefaultPatchScale).
  virtual double PatchScale() const { return DefaultPatchScale(Name()); }
};

// Creates a detector by name, returning at most `max_features` (>= 1) keypoints:
//   "orb"        our ORB-style pyramid detector (OrbDetector, Harris ranking)
//   "orb-grid"   our ORB-SLAM-style grid/quadtree variant (OrbDetector, grid)
//   "opencv-orb" cv::ORB (the baseline), "sift", "brisk", "akaze", "kaze",
//   "fast" (cv::FastFeatureDetector, threshold 20, non-max suppression):
//   OpenCV's detectors with default parameters; those without a feature limit
//   keep the max_features strongest responses (cv::KeyPointsFilter::retainBest).
//   "brisk" gives no keypoints on images with a side below 32 px.
// Throws std::invalid_argument for an unknown name or max_features < 1.
std::unique_ptr<KeypointDetector> CreateKeypointDetector(const std::string& name,
                                                         int max_features);

// Every name CreateKeypointDetector accepts, ours first.
std::vector<std::string> KeypointDetectorNames();

}  // namespace lowvis
