#pragma once
// Options shared by tube designer plugins.
#include <optional>

#include "json/json.hpp"
#include "sets/polytope.hpp"

namespace pcmpc::tube {

/// The box W of a designer's `disturbance` option ({"lower": n, "upper": n}; a Parent's model-error
/// bound W^P), or nothing when the option is absent. Pointers are relative to the options.
inline std::optional<sets::Polytope> disturbanceOption(const nlohmann::json& options, Eigen::Index n) {
  if (!options.contains("disturbance")) return std::nullopt;
  const auto& d = options["disturbance"];
  return sets::Polytope::box(json::readVector(d.at("lower"), "/disturbance/lower", n),
                             json::readVector(d.at("upper"), "/disturbance/upper", n));
}

}  // namespace pcmpc::tube
