// The old side of elsed_ab: compiled against an older revision's sources with
// -Dlowvis=lowvis_old, so that both versions link into one program.
#include <cstdint>
#include <memory>

#include "lowvis/lines/elsed.h"
#include "segment_hash.h"

namespace {
struct OldHandle {
  std::unique_ptr<lowvis::ElsedDetector> detector;
  lowvis::Segments segments;
};
}  // namespace

void* OldElsedCreate(bool jumps) {
  auto* h = new OldHandle;
  h->detector = lowvis::CreateElsed(jumps ? lowvis::ElsedOptions() : lowvis::ElsedNoJumpsOptions());
  return h;
}

size_t OldElsedDetect(void* handle, const cv::Mat& image) {
  auto* h = static_cast<OldHandle*>(handle);
  h->detector->Detect(image, &h->segments);
  return h->segments.size();
}

// The hash of the last detection's segments (segment_hash.h).
uint64_t OldElsedHash(void* handle) { return HashSegments(static_cast<OldHandle*>(handle)->segments); }

void OldElsedDestroy(void* handle) { delete static_cast<OldHandle*>(handle); }
