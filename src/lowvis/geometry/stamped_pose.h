// A trajectory: camera poses at times (the TUM trajectory format's content).
#pragma once

#include <vector>

#include <Eigen/Geometry>

namespace lowvis {

// A pose at a time: the camera's optical centre in the world frame.
struct StampedPose {
  double timestamp = 0;                                          // seconds
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
};
using Trajectory = std::vector<StampedPose>;

}  // namespace lowvis
