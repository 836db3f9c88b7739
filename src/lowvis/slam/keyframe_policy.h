// When a frame becomes a graph node (Hartmann et al., ECMR 2013): after
// `min_rotation_deg` of rotation or `min_translation_m` of translation from
// the last node (5 degrees / 0.1 m, the paper's values; RTAB-Map's
// RGBD/AngularUpdate and LinearUpdate are 0.1 rad / 0.1 m).
#pragma once

#include <Eigen/Geometry>

namespace lowvis::slam {

struct KeyframePolicyOptions {
  double min_rotation_deg = 5.0;   // > 0
  double min_translation_m = 0.1;  // > 0
  void Validate() const;
};

// True when `world_from_cam` has moved far enough from `world_from_last_node`.
bool NeedsKeyframe(const Eigen::Isometry3d& world_from_last_node,
                   const Eigen::Isometry3d& world_from_cam,
                   const KeyframePolicyOptions& options);

}  // namespace lowvis::slam
