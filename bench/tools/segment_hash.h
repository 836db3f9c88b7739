// FNV-1a over the bits of every endpoint coordinate and score of a list of
// segments, in order: equal hashes mean the same segments, bit for bit. A
// template, so that both sides of elsed_ab (lowvis and lowvis_old, compiled
// with -Dlowvis=lowvis_old) use this one definition on their own types.
#pragma once

#include <cstdint>
#include <cstring>

template <class Segments>
uint64_t HashSegments(const Segments& segments) {
  uint64_t hash = 1469598103934665603ULL;
  for (const auto& s : segments) {
    for (const float v : {s.x0, s.y0, s.x1, s.y1, s.score}) {
      uint32_t bits;
      std::memcpy(&bits, &v, sizeof(bits));
      hash = (hash ^ bits) * 1099511628211ULL;
    }
  }
  return hash;
}
