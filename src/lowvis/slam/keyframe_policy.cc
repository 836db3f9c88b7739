#include "lowvis/slam/keyframe_policy.h"

#include <cmath>

#include "lowvis/core/error.h"
#include "lowvis/geometry/rigid_transform.h"

namespace lowvis::slam {

void KeyframePolicyOptions::Validate() const {
  LOWVIS_CHECK_ARG(min_rotation_deg > 0 && std::isfinite(min_rotation_deg),
                   "min_rotation_deg",
                   "a finite value > 0",
                   min_rotation_deg);
  LOWVIS_CHECK_ARG(min_translation_m > 0 && std::isfinite(min_translation_m),
                   "min_translation_m",
                   "a finite value > 0",
                   min_translation_m);
}

bool NeedsKeyframe(const Eigen::Isometry3d& world_from_last_node,
                   const Eigen::Isometry3d& world_from_cam,
                   const KeyframePolicyOptions& options) {
  const Eigen::Isometry3d motion = world_from_last_node.inverse() * world_from_cam;
  return RotationAngleDeg(motion) >= options.min_rotation_deg ||
         motion.translation().norm() >= options.min_translation_m;
}

}  // namespace lowvis::slam
