// Runners shared by `lowvis bench lines`, `lowvis eval lines` and the demo:
// they time and score any LineDetector on lists of images or image pairs.
#pragma once

#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lowvis/eval/line_metrics.h"
#include "lowvis/lines/line_detector.h"

namespace lowvis {

// Makes a fresh detector instance (one per worker thread).
using LineDetectorFactory = std::function<std::unique_ptr<LineDetector>()>;

// Timing of one detector on one image set.
struct LineTiming {
  int images = 0;            // images timed
  int threads = 1;           // worker threads (images are split between them)
  double median_ms = 0;      // median over images of the per-image median over reps
  double min_ms = 0;         // smallest per-image median
  double max_ms = 0;         // largest per-image median
  double mean_segments = 0;  // mean segment count per image
};

// Times several detectors on CV_8UC1 `images`, interleaved so that a drift
// of the machine's speed during the run (frequent on shared VMs) affects
// them alike: per image, `reps` rounds in which every detector is called
// once untimed and once timed (the steady state of back-to-back calls, warm
// buffers and caches). With threads > 1 each worker owns one instance of
// each detector and takes every threads-th image, all workers running at
// once. Returns one timing per factory, in order.
std::vector<LineTiming> TimeLineDetectors(const std::vector<LineDetectorFactory>& factories,
                                          const std::vector<cv::Mat>& images,
                                          int reps,
                                          int threads);

// An image pair related by a known homography (x2 ~ H x1).
struct HomographyPair {
  std::string name;  // e.g. "graf 1-3"
  cv::Mat image1;    // CV_8UC1
  cv::Mat image2;    // CV_8UC1
  cv::Matx33d H;     // maps image 1 pixel centres to image 2
};

// Synthetic pairs: image 2 (same size) shows a seeded random quadrilateral of
// image 1 whose corners are inset by up to `strength` (in [0, 0.4]) of the size.
std::vector<HomographyPair> MakeSyntheticPairs(const std::vector<cv::Mat>& images,
                                               const std::vector<std::string>& names,
                                               uint64_t seed,
                                               double strength);

// Oxford graf pairs img1-imgN (N = 2..6) from DIR/img*.ppm and DIR/H1toNp.
std::vector<HomographyPair> LoadOxfordPairs(const std::string& dir);

// HPatches pairs 1-k for every sequence folder of DIR that has H_1_k files.
std::vector<HomographyPair> LoadHPatchesPairs(const std::string& dir);

// Mean repeatability of a detector over pairs.
RepeatabilityScores EvaluateRepeatability(LineDetector& detector,
                                          const std::vector<HomographyPair>& pairs,
                                          const RepeatabilityOptions& options = {});

}  // namespace lowvis
