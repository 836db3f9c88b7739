#include "lowvis/eval/line_runs.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/rng.h"
#include "lowvis/core/timer.h"
#include "lowvis/eval/homography_io.h"
#include "lowvis/eval/synthetic.h"

namespace lowvis {
namespace fs = std::filesystem;

LineTiming TimeLineDetector(const LineDetectorFactory& factory,
                            const std::vector<cv::Mat>& images,
                            int reps,
                            int threads) {
  LOWVIS_CHECK_ARG(reps >= 1, "reps", ">= 1", reps);
  LineTiming timing;
  timing.images = static_cast<int>(images.size());
  timing.threads = std::max(1, std::min(ResolveThreads(threads), std::max(1, timing.images)));
  if (images.empty()) return timing;
  std::vector<double> per_image_ms(images.size());
  std::vector<size_t> counts(images.size());
  std::vector<std::unique_ptr<LineDetector>> detectors;
  detectors.reserve(static_cast<size_t>(timing.threads));
  for (int t = 0; t < timing.threads; ++t) detectors.push_back(factory());
  ParallelFor(0, timing.threads, timing.threads, [&](int t) {
    LineDetector& detector = *detectors[static_cast<size_t>(t)];
    Segments segments;
    std::vector<double> ms(static_cast<size_t>(reps));
    for (auto i = static_cast<size_t>(t); i < images.size(); i += static_cast<size_t>(timing.threads)) {
      detector.Detect(images[i], &segments);  // warm-up: buffers sized
      for (int r = 0; r < reps; ++r) {
        Timer timer;
        detector.Detect(images[i], &segments);
        ms[static_cast<size_t>(r)] = timer.ElapsedMs();
      }
      per_image_ms[i] = Summarize(ms).median;
      counts[i] = segments.size();
    }
  });
  const SampleStats s = Summarize(per_image_ms);
  timing.median_ms = s.median;
  timing.min_ms = s.min;
  timing.max_ms = s.max;
  double total = 0;
  for (size_t c : counts) total += static_cast<double>(c);
  timing.mean_segments = total / static_cast<double>(images.size());
  return timing;
}

std::vector<HomographyPair> MakeSyntheticPairs(const std::vector<cv::Mat>& images,
                                               const std::vector<std::string>& names,
                                               uint64_t seed,
                                               double strength) {
  LOWVIS_CHECK_ARG(
      names.size() == images.size(), "names", std::to_string(images.size()) + " names", names.size());
  std::vector<HomographyPair> pairs;
  Rng rng(seed);
  for (size_t i = 0; i < images.size(); ++i) {
    HomographyPair p;
    p.name = names[i] + " synthetic";
    p.image1 = images[i];
    // Image 2 views a random quadrilateral inside image 1, so every pixel of
    // image 2 has a source (no artificial black border edges).
    const auto w = static_cast<float>(images[i].cols - 1);
    const auto h = static_cast<float>(images[i].rows - 1);
    auto inset = [&](float extent) { return static_cast<float>(rng.Uniform(0.0, strength) * extent); };
    const cv::Point2f quad[4] = {{inset(w), inset(h)},
                                 {w - inset(w), inset(h)},
                                 {w - inset(w), h - inset(h)},
                                 {inset(w), h - inset(h)}};
    const cv::Point2f corners[4] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
    p.H = cv::Matx33d(cv::getPerspectiveTransform(quad, corners));
    p.image2 = WarpImage(images[i], p.H, images[i].size(), /*replicate_border=*/true);
    pairs.push_back(std::move(p));
  }
  return pairs;
}

std::vector<HomographyPair> LoadOxfordPairs(const std::string& dir) {
  std::vector<HomographyPair> pairs;
  const std::string first = (fs::path(dir) / "img1.ppm").string();
  const cv::Mat image1 = ToGray8(ReadImage(first), first);
  for (int k = 2; k <= 6; ++k) {
    const std::string h_path = (fs::path(dir) / ("H1to" + std::to_string(k) + "p")).string();
    const std::string img_path = (fs::path(dir) / ("img" + std::to_string(k) + ".ppm")).string();
    HomographyPair p;
    p.name = fs::path(dir).filename().string() + " 1-" + std::to_string(k);
    p.image1 = image1;
    p.image2 = ToGray8(ReadImage(img_path), img_path);
    p.H = ReadHomography(h_path);
    pairs.push_back(std::move(p));
  }
  return pairs;
}

std::vector<HomographyPair> LoadHPatchesPairs(const std::string& dir) {
  std::vector<HomographyPair> pairs;
  std::vector<fs::path> sequences;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory()) sequences.push_back(entry.path());
  }
  if (ec) throw IoError(dir, "cannot list directory: " + ec.message());
  std::sort(sequences.begin(), sequences.end());
  for (const fs::path& seq : sequences) {
    if (!fs::exists(seq / "H_1_2")) continue;  // partial sequence without ground truth
    const std::string first = (seq / "1.ppm").string();
    const cv::Mat image1 = ToGray8(ReadImage(first), first);
    for (int k = 2; k <= 6; ++k) {
      const fs::path h_path = seq / ("H_1_" + std::to_string(k));
      if (!fs::exists(h_path)) continue;
      const std::string img_path = (seq / (std::to_string(k) + ".ppm")).string();
      HomographyPair p;
      p.name = seq.filename().string() + " 1-" + std::to_string(k);
      p.image1 = image1;
      p.image2 = ToGray8(ReadImage(img_path), img_path);
      p.H = ReadHomography(h_path.string());
      pairs.push_back(std::move(p));
    }
  }
  return pairs;
}

RepeatabilityScores EvaluateRepeatability(LineDetector& detector,
                                          const std::vector<HomographyPair>& pairs,
                                          const RepeatabilityOptions& options) {
  std::vector<RepeatabilityScores> per_pair;
  Segments s1, s2;
  for (const HomographyPair& p : pairs) {
    detector.Detect(p.image1, &s1);
    detector.Detect(p.image2, &s2);
    per_pair.push_back(LineRepeatability(s1, p.image1.size(), s2, p.image2.size(), p.H, options));
  }
  return MeanRepeatability(per_pair);
}

}  // namespace lowvis
