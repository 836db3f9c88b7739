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

std::vector<LineTiming> TimeLineDetectors(const std::vector<LineDetectorFactory>& factories,
                                          const std::vector<cv::Mat>& images,
                                          int reps,
                                          int threads) {
  LOWVIS_CHECK_ARG(reps >= 1, "reps", ">= 1", reps);
  const size_t nd = factories.size();
  LineTiming base;
  base.images = static_cast<int>(images.size());
  base.threads = std::max(1, std::min(ResolveThreads(threads), std::max(1, base.images)));
  std::vector<LineTiming> timings(nd, base);
  if (images.empty() || nd == 0) return timings;
  // per_image_ms[d][i], counts[d][i]
  std::vector<std::vector<double>> per_image_ms(nd, std::vector<double>(images.size()));
  std::vector<std::vector<size_t>> counts(nd, std::vector<size_t>(images.size()));
  std::vector<std::vector<std::unique_ptr<LineDetector>>> detectors(static_cast<size_t>(base.threads));
  for (auto& mine : detectors) {
    for (const LineDetectorFactory& f : factories) mine.push_back(f());
  }
  ParallelFor(0, base.threads, base.threads, [&](int t) {
    std::vector<std::unique_ptr<LineDetector>>& mine = detectors[static_cast<size_t>(t)];
    Segments segments;
    std::vector<std::vector<double>> ms(nd, std::vector<double>(static_cast<size_t>(reps)));
    for (auto i = static_cast<size_t>(t); i < images.size(); i += static_cast<size_t>(base.threads)) {
      for (int r = 0; r < reps; ++r) {
        for (size_t d = 0; d < nd; ++d) {
          mine[d]->Detect(images[i], &segments);  // untimed: buffers sized, caches warm
          Timer timer;
          mine[d]->Detect(images[i], &segments);
          ms[d][static_cast<size_t>(r)] = timer.ElapsedMs();
          counts[d][i] = segments.size();
        }
      }
      for (size_t d = 0; d < nd; ++d) per_image_ms[d][i] = Summarize(ms[d]).median;
    }
  });
  for (size_t d = 0; d < nd; ++d) {
    const SampleStats s = Summarize(per_image_ms[d]);
    timings[d].median_ms = s.median;
    timings[d].min_ms = s.min;
    timings[d].max_ms = s.max;
    double total = 0;
    for (size_t c : counts[d]) total += static_cast<double>(c);
    timings[d].mean_segments = total / static_cast<double>(images.size());
  }
  return timings;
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
