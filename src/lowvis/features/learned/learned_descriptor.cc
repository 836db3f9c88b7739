#include "lowvis/features/learned/learned_descriptor.h"

#include <cmath>

#include "lowvis/core/error.h"
#include "lowvis/features/learned/box_descriptor.h"
#include "lowvis/features/learned/hashsift.h"

namespace lowvis {
namespace {

void CheckOptions(const LearnedDescriptorOptions& o) {
  LOWVIS_CHECK_ARG(std::isfinite(o.patch_scale) && o.patch_scale > 0 && o.patch_scale <= 100,
                   "patch_scale", "a number in (0, 100]", o.patch_scale);
  LOWVIS_CHECK_ARG(o.threads >= 0 && o.threads <= 256, "threads", "0..256", o.threads);
}

}  // namespace

BoxDescriptorExtractor::BoxDescriptorExtractor(BoxTable table, const LearnedDescriptorOptions& options)
    : table_(std::move(table)), options_(options) {
  CheckOptions(options_);
  LOWVIS_CHECK_ARG(table_.bits == 256 || table_.bits == 512, "table.bits", "256 or 512", table_.bits);
  LOWVIS_CHECK_ARG(static_cast<int>(table_.features.size()) == table_.bits, "table.features",
                   std::to_string(table_.bits), table_.features.size());
  for (const BoxFeature& f : table_.features) {
    LOWVIS_CHECK_ARG(IsValidBoxFeature(f), "table.features", "boxes inside the 32x32 patch, r in 1..7", f.r);
  }
}

int BoxDescriptorExtractor::Norm() const { return cv::NORM_HAMMING; }

void BoxDescriptorExtractor::Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
                                     cv::Mat* descriptors) const {
  const cv::Mat gray = PrepareCompute(image, keypoints, descriptors, DescriptorBytes(), CV_8U);
  if (keypoints->empty()) return;
  ComputeBoxDescriptors(gray, *keypoints, table_, options_.patch_scale, options_.threads, descriptors);
}

void BoxDescriptorExtractor::ComputeFromPatches(const cv::Mat& patches, cv::Mat* descriptors) const {
  ComputeBoxDescriptorsFromPatches(patches, table_, descriptors);
}

HashSiftExtractor::HashSiftExtractor(HashSiftTable table, const LearnedDescriptorOptions& options)
    : table_(std::move(table)), options_(options) {
  CheckOptions(options_);
  LOWVIS_CHECK_ARG(table_.bits == 256 || table_.bits == 512, "table.bits", "256 or 512", table_.bits);
  LOWVIS_CHECK_ARG(table_.weights.size() == static_cast<size_t>(table_.bits) * 129, "table.weights",
                   std::to_string(table_.bits * 129), table_.weights.size());
}

int HashSiftExtractor::Norm() const { return cv::NORM_HAMMING; }

void HashSiftExtractor::Compute(const cv::Mat& image, std::vector<cv::KeyPoint>* keypoints,
                                cv::Mat* descriptors) const {
  const cv::Mat gray = PrepareCompute(image, keypoints, descriptors, DescriptorBytes(), CV_8U);
  if (keypoints->empty()) return;
  ComputeHashSift(gray, *keypoints, table_, options_.patch_scale, options_.threads, descriptors);
}

void HashSiftExtractor::ComputeFromPatches(const cv::Mat& patches, cv::Mat* descriptors) const {
  ComputeHashSiftFromPatches(patches, table_, descriptors);
}

std::pair<std::string, std::string> SplitDetectorSuffix(const std::string& name) {
  const size_t at = name.find('@');
  if (at == std::string::npos) return {name, std::string()};
  return {name.substr(0, at), name.substr(at + 1)};
}

std::unique_ptr<DescriptorExtractor> CreateLearnedDescriptor(const std::string& name,
                                                             const LearnedDescriptorOptions& options) {
  LearnedDescriptorOptions o = options;
  const auto [base, detector] = SplitDetectorSuffix(name);
  if (name.find('@') != std::string::npos) o.patch_scale = DefaultPatchScale(detector);
  bool known = false;
  for (const std::string& n : LearnedDescriptorNames()) known = known || n == base;
  if (!known) {
    ThrowBadArgument("descriptor", "beblid-256, beblid-512, bad-256, bad-512, hashsift-256 or hashsift-512 (optionally @DETECTOR)", name);
  }
  if (base.rfind("hashsift", 0) == 0) return std::make_unique<HashSiftExtractor>(EmbeddedHashSiftTable(base), o);
  return std::make_unique<BoxDescriptorExtractor>(EmbeddedBoxTable(base), o);
}

std::unique_ptr<DescriptorExtractor> CreateLearnedDescriptor(const std::string& name,
                                                             const std::string& detector) {
  LearnedDescriptorOptions o;
  o.patch_scale = DefaultPatchScale(detector);
  return CreateLearnedDescriptor(name, o);
}

std::unique_ptr<DescriptorExtractor> LoadLearnedDescriptor(const std::string& path,
                                                           const LearnedDescriptorOptions& options) {
  const std::string text = ReadTextFile(path);
  if (TableKind(text, path) == "hashsift") {
    return std::make_unique<HashSiftExtractor>(ParseHashSiftTable(text, path), options);
  }
  return std::make_unique<BoxDescriptorExtractor>(ParseBoxTable(text, path), options);
}

namespace {
bool IsLearnedName(const std::string& name) {
  const std::string base = SplitDetectorSuffix(name).first;
  for (const std::string& n : LearnedDescriptorNames()) {
    if (n == base) return true;
  }
  return false;
}
}  // namespace

std::unique_ptr<DescriptorExtractor> CreateAnyDescriptorExtractor(const std::string& name,
                                                                  const std::string& detector) {
  if (IsLearnedName(name)) {
    if (name.find('@') != std::string::npos) return CreateLearnedDescriptor(name);
    return CreateLearnedDescriptor(name, detector);
  }
  return CreateDescriptorExtractor(name, detector);
}

std::vector<std::string> AllDescriptorExtractorNames() {
  std::vector<std::string> names = DescriptorExtractorNames();
  for (const std::string& n : LearnedDescriptorNames()) names.push_back(n);
  return names;
}

std::string DefaultDetectorForAny(const std::string& descriptor) {
  if (IsLearnedName(descriptor)) {
    const std::string detector = SplitDetectorSuffix(descriptor).second;
    return descriptor.find('@') == std::string::npos ? "orb" : detector;
  }
  return DefaultDetectorFor(descriptor);
}

void RegisterLearnedDescriptors() {
  for (const std::string& name : LearnedDescriptorNames()) {
    RegisterDescriptorExtractor(
        name, [name](const std::string& detector) { return CreateLearnedDescriptor(name, detector); }, "orb");
  }
}

bool ComputeLearnedFromPatches(const DescriptorExtractor& extractor, const cv::Mat& patches,
                               cv::Mat* descriptors) {
  if (const auto* box = dynamic_cast<const BoxDescriptorExtractor*>(&extractor)) {
    box->ComputeFromPatches(patches, descriptors);
    return true;
  }
  if (const auto* hs = dynamic_cast<const HashSiftExtractor*>(&extractor)) {
    hs->ComputeFromPatches(patches, descriptors);
    return true;
  }
  return false;
}

}  // namespace lowvis
