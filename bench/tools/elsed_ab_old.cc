// The old side of elsed_ab: compiled against an older revision's sources with
// -Dlowvis=lowvis_old, so that both versions link into one program.
#include <cstdint>
#include <cstring>
#include <memory>

#include "lowvis/lines/elsed.h"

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

// FNV-1a over the bits of every endpoint coordinate and score of the last
// detection, in order (equal hashes: the same segments, bit for bit).
uint64_t OldElsedHash(void* handle) {
  uint64_t hash = 1469598103934665603ULL;
  for (const auto& s : static_cast<OldHandle*>(handle)->segments) {
    for (const float v : {s.x0, s.y0, s.x1, s.y1, s.score}) {
      uint32_t bits;
      std::memcpy(&bits, &v, sizeof(bits));
      hash = (hash ^ bits) * 1099511628211ULL;
    }
  }
  return hash;
}

void OldElsedDestroy(void* handle) { delete static_cast<OldHandle*>(handle); }
