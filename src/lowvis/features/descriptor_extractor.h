// Descriptors behind one interface: our BRIEF and adapters for OpenCV's ORB,
// BRISK, AKAZE, KAZE and SIFT descriptors. Descriptors are an N x bytes CV_8U
// matrix (binary, cv::NORM_HAMMING) or an N x dims CV_32F matrix (cv::NORM_L2).
//
// Contract of Compute (checked by the conformance suite, descriptor_conformance_test.cc):
//  - the image is 8-bit gray, BGR or BGRA (any ROI); other types throw
//    std::invalid_argument; an empty image with keypoints throws;
//  - no keypoints give a 0-row matrix of the right width and type;
//  - afterwards descriptors->rows == keypoints->size() and row i belongs to
//    (*keypoints)[i]. Our descriptors never remove or change keypoints. The
//    OpenCV adapters may remove keypoints they cannot describe (ORB and BRISK
//    near the border); the kept keypoints stay in their input order and keep
//    their fields, except that AKAZE and KAZE write their own orientation into
//    angle;
//  - the result is deterministic and Compute is reentrant.
// Which keypoints an adapter accepts:
//  - "orb" describes any keypoints: the pyramid level is derived from the size
//    (octave = round(log(size / 31) / log(1.2))), so it needs no ORB octave.
//  - "sift" describes any keypoints: a keypoint whose octave is not SIFT's
//    packed octave/layer consistent with its size gets one derived from the
//    size for the computation (its own octave is kept in the output).
//  - "akaze" and "kaze" need keypoints of their own detector (CreateKeypointDetector
//    "akaze" / "kaze"), whose class_id names the scale-space level; other
//    keypoints throw std::invalid_argument (they are not re-detected).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/features/keypoint_detector.h"

namespace lowvis {

class DescriptorExtractor {
 public:
  virtual ~DescriptorExtractor() = default;
  // The registry name ("orb", "brief", ...).
  virtual std::string Name() const = 0;
  // Bytes per descriptor row (a CV_32F row of d values has 4*d bytes).
  virtual int DescriptorBytes() const = 0;
  // CV_8U (binary) or CV_32F.
  virtual int DescriptorType() const = 0;
  // cv::NORM_HAMMING or cv::NORM_L2.
  virtual int Norm() const = 0;
  // Describes keypoints of an 8-bit image; see the contract above.
  virtual void Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
                       cv::Mat* descriptors) const = 0;
};

// Creates an extractor by name:
//   "brief" ours (BriefExtractor, 256 bits, unsteered, patch scale of "orb" keypoints)
//   "orb" (cv::ORB descriptor, 32 bytes), "brisk" (64 bytes), "akaze" (MLDB, 61
//   bytes), "kaze" (64 floats), "sift" (128 floats): OpenCV's, default parameters.
// Throws std::invalid_argument for an unknown name.
std::unique_ptr<DescriptorExtractor> CreateDescriptorExtractor(const std::string& name);

// The same, for keypoints of `detector`: patch-based descriptors of ours
// sample a window of DefaultPatchScale(detector) * kp.size (OpenCV adapters
// ignore it). Throws std::invalid_argument for unknown names.
std::unique_ptr<DescriptorExtractor> CreateDescriptorExtractor(const std::string& name,
                                                               const std::string& detector);

// Every name CreateDescriptorExtractor accepts: the built-in ones (ours
// first), then the registered ones in registration order.
std::vector<std::string> DescriptorExtractorNames();

// Makes an extractor for keypoints of `detector` (a KeypointDetectorNames() name).
using DescriptorFactory =
    std::function<std::unique_ptr<DescriptorExtractor>(const std::string& detector)>;

// Adds a named extractor defined in a higher layer (e.g. the learned
// descriptors of lowvis_learned) to CreateDescriptorExtractor,
// DescriptorExtractorNames and DefaultDetectorFor, so that every command that
// takes a descriptor name accepts it. Registering a name again replaces its
// factory; a built-in name throws std::invalid_argument. Thread-safe.
void RegisterDescriptorExtractor(const std::string& name, DescriptorFactory factory,
                                 const std::string& default_detector = "orb");

// The detector whose keypoints a descriptor is meant for: "sift", "akaze",
// "kaze", "brisk" -> themselves; "orb", "brief" -> "orb". Throws
// std::invalid_argument for an unknown name.
std::string DefaultDetectorFor(const std::string& descriptor);

// Validates the common arguments of Compute and returns the gray image:
// non-null pointers, 8-bit 1/3/4-channel image, non-empty when there are
// keypoints, finite keypoint coordinates and sizes. Sets *descriptors to a
// 0 x cols matrix of `type` when there are no keypoints (then returns an empty Mat).
cv::Mat PrepareCompute(const cv::Mat& image, const std::vector<cv::KeyPoint>* keypoints,
                       cv::Mat* descriptors, int bytes, int type);

}  // namespace lowvis
