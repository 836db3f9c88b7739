#include "lowvis/slam/slam_options.h"

#include <functional>
#include <map>
#include <sstream>
#include <type_traits>

#include "lowvis/core/error.h"

namespace lowvis::slam {
namespace {

// A field: how to write it from text and read it as text.
struct Field {
  std::function<void(SlamOptions*, const std::string&)> set;
  std::function<std::string(const SlamOptions&)> get;
};

template <typename T>
T Parse(const std::string& key, const std::string& text) {
  std::istringstream is(text);
  T value{};
  if constexpr (std::is_same_v<T, bool>) {
    if (text == "true" || text == "1") return true;
    if (text == "false" || text == "0") return false;
    ThrowBadArgument(key, "true|false|1|0", text);
  } else {
    is >> value;
    if (!is || !is.eof()) ThrowBadArgument(key, "a number", text);
  }
  return value;
}

template <typename T>
std::string Show(const T& v) {
  std::ostringstream os;
  if constexpr (std::is_same_v<T, bool>) {
    os << (v ? "true" : "false");
  } else {
    os << v;
  }
  return os.str();
}

#define LOWVIS_FIELD(map, key, type, expr)                                       \
  map[key] = Field {                                                             \
    [](SlamOptions* o, const std::string& t) { o->expr = Parse<type>(key, t); }, \
        [](const SlamOptions& o) { return Show<type>(o.expr); }                  \
  }

const std::map<std::string, Field>& Fields() {
  static const std::map<std::string, Field> fields = [] {
    std::map<std::string, Field> m;
    m["descriptor"] = Field{[](SlamOptions* o, const std::string& t) { o->descriptor = t; },
                            [](const SlamOptions& o) { return o.descriptor; }};
    m["detector"] = Field{[](SlamOptions* o, const std::string& t) { o->detector = t; },
                          [](const SlamOptions& o) { return o.detector; }};
    LOWVIS_FIELD(m, "max_features", int, max_features);
    LOWVIS_FIELD(m, "depth.min_depth_m", double, depth.min_depth_m);
    LOWVIS_FIELD(m, "depth.max_depth_m", double, depth.max_depth_m);
    LOWVIS_FIELD(m, "depth.max_edge_ratio", double, depth.max_edge_ratio);
    LOWVIS_FIELD(m, "odometry.window_s", double, odometry.window_s);
    LOWVIS_FIELD(m, "odometry.min_window_frames", int, odometry.min_window_frames);
    LOWVIS_FIELD(m, "odometry.max_window_frames", int, odometry.max_window_frames);
    LOWVIS_FIELD(m, "odometry.ratio", float, odometry.ratio);
    LOWVIS_FIELD(m, "odometry.pnp.reprojection_px", double, odometry.pnp.reprojection_px);
    LOWVIS_FIELD(m, "odometry.pnp.max_iterations", int, odometry.pnp.max_iterations);
    LOWVIS_FIELD(m, "odometry.pnp.confidence", double, odometry.pnp.confidence);
    LOWVIS_FIELD(m, "odometry.pnp.min_inliers", int, odometry.pnp.min_inliers);
    LOWVIS_FIELD(m, "odometry.pnp.refine", bool, odometry.pnp.refine);
    LOWVIS_FIELD(m, "odometry.relocalisation_keyframes", int, odometry.relocalisation_keyframes);
    LOWVIS_FIELD(m, "odometry.threads", int, odometry.threads);
    LOWVIS_FIELD(m, "keyframes.min_rotation_deg", double, keyframes.min_rotation_deg);
    LOWVIS_FIELD(m, "keyframes.min_translation_m", double, keyframes.min_translation_m);
    LOWVIS_FIELD(m, "links.ratio", float, links.ratio);
    LOWVIS_FIELD(m, "links.ransac.inlier_threshold_m", double, links.ransac.inlier_threshold_m);
    LOWVIS_FIELD(m, "links.ransac.max_iterations", int, links.ransac.max_iterations);
    LOWVIS_FIELD(m, "links.ransac.stop_inlier_ratio", double, links.ransac.stop_inlier_ratio);
    LOWVIS_FIELD(m, "links.ransac.min_inliers", int, links.ransac.min_inliers);
    LOWVIS_FIELD(m, "links.ransac.min_sigma_m", double, links.ransac.min_sigma_m);
    LOWVIS_FIELD(m, "loops.repository.tables", int, loops.repository.tables);
    LOWVIS_FIELD(m, "loops.repository.key_bits", int, loops.repository.key_bits);
    LOWVIS_FIELD(m, "loops.repository.max_distance", int, loops.repository.max_distance);
    LOWVIS_FIELD(m, "loops.repository.min_votes", int, loops.repository.min_votes);
    LOWVIS_FIELD(m, "loops.max_candidates", int, loops.max_candidates);
    LOWVIS_FIELD(m, "loops.exclude_recent_s", double, loops.exclude_recent_s);
    LOWVIS_FIELD(m, "graph.max_iterations", int, graph.max_iterations);
    LOWVIS_FIELD(m, "graph.error_threshold_m", double, graph.error_threshold_m);
    LOWVIS_FIELD(m, "graph.error_threshold_deg", double, graph.error_threshold_deg);
    LOWVIS_FIELD(m, "graph.covariance_growth", double, graph.covariance_growth);
    LOWVIS_FIELD(m, "graph.max_covariance_scale", double, graph.max_covariance_scale);
    LOWVIS_FIELD(m, "graph.adapt_covariances", bool, graph.adapt_covariances);
    LOWVIS_FIELD(m, "graph.max_rounds", int, graph.max_rounds);
    LOWVIS_FIELD(m, "graph.threads", int, graph.threads);
    LOWVIS_FIELD(m, "window_links", int, window_links);
    LOWVIS_FIELD(m, "proximity_candidates", int, proximity_candidates);
    LOWVIS_FIELD(m, "proximity_m", double, proximity_m);
    LOWVIS_FIELD(m, "proximity_deg", double, proximity_deg);
    LOWVIS_FIELD(m, "fallback_sigma_m", double, fallback_sigma_m);
    LOWVIS_FIELD(m, "fallback_sigma_deg", double, fallback_sigma_deg);
    LOWVIS_FIELD(m, "max_lost_frames", int, max_lost_frames);
    LOWVIS_FIELD(m, "links.refine", bool, links.refine);
    LOWVIS_FIELD(m, "nearest_node", bool, nearest_node);
    LOWVIS_FIELD(m, "odometry.refine_with_depth", bool, odometry.refine_with_depth);
    LOWVIS_FIELD(m, "odometry.refine_sigma_px", double, odometry.refine_sigma_px);
    LOWVIS_FIELD(m, "compensate_depth_delay", bool, compensate_depth_delay);
    LOWVIS_FIELD(m, "odometry.duplicate_radius_m", double, odometry.duplicate_radius_m);
    LOWVIS_FIELD(m, "threaded", bool, threaded);
    return m;
  }();
  return fields;
}

}  // namespace

void SetSlamOption(SlamOptions* options, const std::string& key, const std::string& value) {
  LOWVIS_CHECK_ARG(options != nullptr, "options", "non-null", "null");
  const auto it = Fields().find(key);
  if (it == Fields().end()) {
    std::string known;
    for (const auto& [name, field] : Fields()) known += (known.empty() ? "" : ", ") + name;
    ThrowBadArgument("option", "one of " + known, key);
  }
  it->second.set(options, value);
}

void SetSlamOption(SlamOptions* options, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  LOWVIS_CHECK_ARG(eq != std::string::npos && eq > 0, "option", "KEY=VALUE", assignment);
  SetSlamOption(options, assignment.substr(0, eq), assignment.substr(eq + 1));
}

std::vector<std::string> DescribeSlamOptions(const SlamOptions& options) {
  std::vector<std::string> out;
  for (const auto& [name, field] : Fields()) out.push_back(name + "=" + field.get(options));
  return out;
}

}  // namespace lowvis::slam
