// Sanity check of keypoint-mode extraction on real images: for each image, a
// random view (MakeSequence, views 2..6), 2000 ORB keypoints in both, NN
// matching with the ratio test 0.8, and the fraction of matches within 3 px
// of the ground-truth homography (an MMA@3 proxy), per descriptor.
// Usage: lowvis_learned_match_check IMAGE...
#include <cstdio>
#include <map>

#include <opencv2/features2d.hpp>

#include "lowvis/core/image.h"
#include "lowvis/eval/sequences.h"
#include "lowvis/features/keypoint_detector.h"
#include "lowvis/features/learned/learned_descriptor.h"

using namespace lowvis;

int main(int argc, char** argv) {
  const std::vector<std::string> names = {"orb", "brief", "sift", "beblid-256", "beblid-512",
                                          "bad-256", "bad-512", "hashsift-256", "hashsift-512"};
  std::map<std::string, std::pair<double, int>> acc;
  const auto det = CreateKeypointDetector("orb", 2000);
  for (int a = 1; a < argc; ++a) {
    const cv::Mat img = ToGray8(ReadImage(argv[a]), "image");
    const Sequence seq = MakeSequence(img, 100 + static_cast<uint64_t>(a));
    for (int v = 1; v < 6; ++v) {
      std::vector<cv::KeyPoint> k1, k2;
      det->Detect(seq.images[0], &k1);
      det->Detect(seq.images[static_cast<size_t>(v)], &k2);
      for (const std::string& n : names) {
        auto ex = CreateAnyDescriptorExtractor(n);
        std::vector<cv::KeyPoint> a1 = k1, a2 = k2;
        cv::Mat d1, d2;
        ex->Compute(seq.images[0], &a1, &d1);
        ex->Compute(seq.images[static_cast<size_t>(v)], &a2, &d2);
        cv::BFMatcher m(ex->Norm());
        std::vector<std::vector<cv::DMatch>> knn;
        m.knnMatch(d1, d2, knn, 2);
        int good = 0, total = 0;
        for (const auto& p : knn) {
          if (p.size() < 2 || p[0].distance > 0.8f * p[1].distance) continue;
          ++total;
          const cv::Point2f q = a1[static_cast<size_t>(p[0].queryIdx)].pt;
          const cv::Vec3d h = seq.H[static_cast<size_t>(v)] * cv::Vec3d(q.x, q.y, 1);
          const cv::Point2f t = a2[static_cast<size_t>(p[0].trainIdx)].pt;
          if (std::hypot(h[0] / h[2] - t.x, h[1] / h[2] - t.y) < 3) ++good;
        }
        acc[n].first += total ? static_cast<double>(good) / total : 0;
        acc[n].second += 1;
      }
    }
  }
  for (const std::string& n : names) std::printf("%-13s MMA@3 %.3f\n", n.c_str(), acc[n].first / acc[n].second);
  return 0;
}
