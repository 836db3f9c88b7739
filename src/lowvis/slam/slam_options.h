// SlamOptions by name, for command lines and bindings: "key=value" pairs
// such as "odometry.window_s=0.5" or "proximity_candidates=0". Every field
// of SlamOptions and its nested option structs has a name (SlamOptionNames).
#pragma once

#include <string>
#include <vector>

#include "lowvis/slam/slam_system.h"

namespace lowvis::slam {

// Sets one field. std::invalid_argument naming the key for an unknown key,
// and naming the key and the value for a value that does not parse. The
// options are not validated here (SlamSystem does it).
void SetSlamOption(SlamOptions* options, const std::string& key, const std::string& value);
// "key=value"; std::invalid_argument without '='.
void SetSlamOption(SlamOptions* options, const std::string& assignment);
// Every key SetSlamOption accepts, with its current value in `options`
// ("key=value"), sorted.
std::vector<std::string> DescribeSlamOptions(const SlamOptions& options);

}  // namespace lowvis::slam
