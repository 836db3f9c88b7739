// Our learned binary descriptors behind DescriptorExtractor:
//   "beblid-256", "beblid-512"   BEBLID (PRL 2020), boosted box differences
//   "bad-256", "bad-512"         BAD (RA-L 2021), triplet-selected box differences
//   "hashsift-256", "hashsift-512" HashSIFT (RA-L 2021)
// with parameter tables from our own training (data/descriptors, compiled in).
// Every keypoint is described: row i always belongs to keypoint i, keypoints
// are never removed or changed.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lowvis/features/descriptor_extractor.h"
#include "lowvis/features/learned/learned_tables.h"

namespace lowvis {

struct LearnedDescriptorOptions {
  double patch_scale = 1.0;  // window = patch_scale * kp.size (DefaultPatchScale of the detector)
  int threads = 1;           // threads over keypoints (0 = all hardware threads)
};

// BEBLID or BAD from a box table.
class BoxDescriptorExtractor : public DescriptorExtractor {
 public:
  BoxDescriptorExtractor(BoxTable table, const LearnedDescriptorOptions& options);
  std::string Name() const override { return table_.name; }
  int DescriptorBytes() const override { return table_.bits / 8; }
  int DescriptorType() const override { return CV_8U; }
  int Norm() const override;
  void Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
               cv::Mat* descriptors) const override;
  // Patch mode: stacked 32x32 CV_8UC1 patches (32 x 32N) -> N rows.
  void ComputeFromPatches(const cv::Mat& patches, cv::Mat* descriptors) const;
  const BoxTable& table() const { return table_; }

 private:
  BoxTable table_;
  LearnedDescriptorOptions options_;
};

// HashSIFT from a projection table.
class HashSiftExtractor : public DescriptorExtractor {
 public:
  HashSiftExtractor(HashSiftTable table, const LearnedDescriptorOptions& options);
  std::string Name() const override { return table_.name; }
  int DescriptorBytes() const override { return table_.bits / 8; }
  int DescriptorType() const override { return CV_8U; }
  int Norm() const override;
  void Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
               cv::Mat* descriptors) const override;
  void ComputeFromPatches(const cv::Mat& patches, cv::Mat* descriptors) const;
  const HashSiftTable& table() const { return table_; }

 private:
  HashSiftTable table_;
  LearnedDescriptorOptions options_;
};

// Creates a learned descriptor by name with its compiled-in table. The name
// may end in "@DETECTOR" ("beblid-256@sift") to use DefaultPatchScale(DETECTOR)
// instead of options.patch_scale. Throws std::invalid_argument for an unknown
// name and IoError if the table was not compiled in.
std::unique_ptr<DescriptorExtractor> CreateLearnedDescriptor(const std::string& name,
                                                             const LearnedDescriptorOptions& options = {});

// The same with the patch scale of `detector` (DefaultPatchScale).
std::unique_ptr<DescriptorExtractor> CreateLearnedDescriptor(const std::string& name,
                                                             const std::string& detector);

// A learned descriptor from a table file (any kind), e.g. a fresh training output.
std::unique_ptr<DescriptorExtractor> LoadLearnedDescriptor(const std::string& path,
                                                           const LearnedDescriptorOptions& options = {});

// "NAME@DETECTOR" split at the first '@': {NAME, DETECTOR}; {NAME, ""}
// without one. The one parser of that suffix (CLI and library).
std::pair<std::string, std::string> SplitDetectorSuffix(const std::string& name);

// Integration helpers (lowvis_features cannot call into this layer without a
// dependency cycle, so callers above both use these):
// Any descriptor name: ours (optionally "NAME@DETECTOR") or one of
// CreateDescriptorExtractor's, for keypoints of `detector`.
std::unique_ptr<DescriptorExtractor> CreateAnyDescriptorExtractor(const std::string& name,
                                                                  const std::string& detector = "orb");
// DescriptorExtractorNames() followed by LearnedDescriptorNames().
std::vector<std::string> AllDescriptorExtractorNames();
// DefaultDetectorFor, with "orb" for ours.
std::string DefaultDetectorForAny(const std::string& descriptor);

// Registers the six learned descriptors with CreateDescriptorExtractor (see
// RegisterDescriptorExtractor), default detector "orb", so that every caller
// of the registry accepts their names. Idempotent and thread-safe; programs
// call it once at start-up.
void RegisterLearnedDescriptors();

// Patch mode for any DescriptorExtractor that is one of ours; false otherwise.
bool ComputeLearnedFromPatches(const DescriptorExtractor& extractor, const cv::Mat& patches,
                               cv::Mat* descriptors);

}  // namespace lowvis
