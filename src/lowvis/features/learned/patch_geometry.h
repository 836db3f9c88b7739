// Keypoint -> canonical patch geometry shared by BEBLID, BAD and HashSIFT
// (METHODS §1.4): the canonical 32x32 patch has pixel centres 0..31 and its
// centre at (15.5, 15.5); patch point (u, v) maps to the image point
//   kp.pt + s * R(angle) * (u - 15.5, v - 15.5),   s = patch_scale * kp.size / 32,
// with R the rotation by kp.angle degrees in image axes (x right, y down) and
// no rotation when kp.angle < 0 (OpenCV's -1). A keypoint of size <= 0 uses
// s = 1 (as our BRIEF); s is capped at kMaxPatchStep so that every sum stays
// exact. A pre-cropped 32x32 patch is the keypoint (15.5, 15.5), size 32,
// angle -1, patch_scale 1 of that patch (the patch-mode API).
// Departure from the published code: the centre is 15.5 (the true centre of
// 32 pixel centres), not 16, and rounding is floor(x + 0.5), exact for
// negative coordinates too.
#pragma once

#include <algorithm>
#include <cmath>

#include <opencv2/core/types.hpp>

namespace lowvis {

// Largest patch step s (image pixels per canonical pixel) honoured; larger
// keypoints are described at this step.
inline constexpr float kMaxPatchStep = 128.0f;

// Similarity from canonical patch coordinates to image coordinates.
struct PatchFrame {
  float cx = 0, cy = 0;  // keypoint position
  float a = 1, b = 0;    // s*cos(angle), s*sin(angle)
  float s = 1;           // step

  // Image point of patch point (u, v), as (x, y).
  float X(float u, float v) const { return cx + a * (u - 15.5f) - b * (v - 15.5f); }
  float Y(float u, float v) const { return cy + b * (u - 15.5f) + a * (v - 15.5f); }
};

// The frame of a keypoint (finite fields expected; non-finite ones give the
// identity frame at the origin).
inline PatchFrame MakePatchFrame(const cv::KeyPoint& kp, double patch_scale) {
  PatchFrame f;
  if (!std::isfinite(kp.pt.x) || !std::isfinite(kp.pt.y)) return f;
  f.cx = kp.pt.x;
  f.cy = kp.pt.y;
  double s = 1.0;
  if (std::isfinite(kp.size) && kp.size > 0 && std::isfinite(patch_scale) && patch_scale > 0) {
    s = patch_scale * kp.size / 32.0;
  }
  s = std::min(s, static_cast<double>(kMaxPatchStep));
  f.s = static_cast<float>(s);
  if (std::isfinite(kp.angle) && kp.angle >= 0) {
    const double rad = kp.angle * (3.14159265358979323846 / 180.0);
    f.a = static_cast<float>(s * std::cos(rad));
    f.b = static_cast<float>(s * std::sin(rad));
  } else {
    f.a = f.s;
    f.b = 0;
  }
  return f;
}

// floor(v + 0.5) as int, with v clamped to +-2^24 first (never overflows).
inline int RoundCoord(float v) {
  v = std::min(std::max(v, -16777216.0f), 16777216.0f);
  return static_cast<int>(std::floor(v + 0.5f));
}

}  // namespace lowvis
