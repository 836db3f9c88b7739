// Test-only: the TUM fr1 Kinect calibration (ORB-SLAM2's TUM1.yaml,
// ../shared/docs/SLAM_VPR.md §1.3), with or without its distortion, for tests
// of the layers below lowvis_eval (which has TumCamera).
#pragma once

#include "lowvis/geometry/camera.h"

namespace lowvis::testing {

inline PinholeCamera Fr1Camera(bool with_distortion = true) {
  PinholeCamera c;
  c.fx = 517.306408;
  c.fy = 516.469215;
  c.cx = 318.643040;
  c.cy = 255.313989;
  if (with_distortion) c.distortion = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};
  return c;
}

}  // namespace lowvis::testing
