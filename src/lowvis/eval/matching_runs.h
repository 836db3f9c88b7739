// Running a detector + descriptor + matcher on image pairs with ground-truth
// homographies, for `lowvis match`, `lowvis eval matching` and the demo.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/eval/line_runs.h"
#include "lowvis/eval/matching_metrics.h"
#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/geometry/homography.h"
#include "lowvis/match/matcher.h"

namespace lowvis {

// Keypoints, descriptors, matches and the robust homography of one pair.
struct PairFeatures {
  std::vector<cv::KeyPoint> keypoints1, keypoints2;
  cv::Mat descriptors1, descriptors2;
  std::vector<cv::DMatch> matches;  // query = image 1, train = image 2
  HomographyEstimate estimate;      // from the matches
  double detect_ms = 0;             // both images
  double describe_ms = 0;           // both images
  double match_ms = 0;
};

// Detects, describes and matches (options.threads also drives the matcher),
// then estimates the homography from the matches.
PairFeatures MatchImagePair(const KeypointDetector& detector, const DescriptorExtractor& extractor,
                            const cv::Mat& image1, const cv::Mat& image2, const MatchOptions& match,
                            const HomographyOptions& homography);

// MatchImagePair + EvaluatePairMatches + the corner error of the estimate
// (infinite when estimation failed).
PairMatchingResult EvaluateImagePair(const KeypointDetector& detector,
                                     const DescriptorExtractor& extractor,
                                     const HomographyPair& pair, const MatchOptions& match,
                                     const HomographyOptions& homography,
                                     const MatchingMetricOptions& metrics);

}  // namespace lowvis
