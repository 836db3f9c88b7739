#include "lowvis/eval/matching_runs.h"

#include <limits>

#include "lowvis/core/timer.h"

namespace lowvis {

PairFeatures MatchImagePair(const KeypointDetector& detector, const DescriptorExtractor& extractor,
                            const cv::Mat& image1, const cv::Mat& image2, const MatchOptions& match,
                            const HomographyOptions& homography) {
  PairFeatures f;
  Timer timer;
  detector.Detect(image1, &f.keypoints1);
  detector.Detect(image2, &f.keypoints2);
  f.detect_ms = timer.ElapsedMs();
  timer.Reset();
  extractor.Compute(image1, &f.keypoints1, &f.descriptors1);
  extractor.Compute(image2, &f.keypoints2, &f.descriptors2);
  f.describe_ms = timer.ElapsedMs();
  timer.Reset();
  if (!f.keypoints1.empty() && !f.keypoints2.empty()) {
    f.matches = Match(f.descriptors1, f.descriptors2, extractor.Norm(), match);
  }
  f.match_ms = timer.ElapsedMs();
  std::vector<cv::Point2f> from, to;
  from.reserve(f.matches.size());
  to.reserve(f.matches.size());
  for (const cv::DMatch& m : f.matches) {
    from.push_back(f.keypoints1[m.queryIdx].pt);
    to.push_back(f.keypoints2[m.trainIdx].pt);
  }
  f.estimate = EstimateHomography(from, to, homography);
  return f;
}

PairMatchingResult EvaluateImagePair(const KeypointDetector& detector,
                                     const DescriptorExtractor& extractor,
                                     const HomographyPair& pair, const MatchOptions& match,
                                     const HomographyOptions& homography,
                                     const MatchingMetricOptions& metrics) {
  const PairFeatures f = MatchImagePair(detector, extractor, pair.image1, pair.image2, match, homography);
  PairMatchingResult r = EvaluatePairMatches(f.keypoints1, pair.image1.size(), f.keypoints2,
                                             pair.image2.size(), f.matches, pair.H, metrics);
  r.name = pair.name;
  r.inliers = f.estimate.num_inliers;
  r.corner_error_px = f.estimate.ok ? CornerError(f.estimate.H, pair.H, pair.image1.size())
                                    : std::numeric_limits<double>::infinity();
  r.ms = f.detect_ms + f.describe_ms + f.match_ms;
  return r;
}

}  // namespace lowvis
