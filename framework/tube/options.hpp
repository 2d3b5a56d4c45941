#pragma once
// Helpers for tube designer plugins' options.
#include <optional>

#include "plugin/box_option.hpp"
#include "sets/polytope.hpp"
#include "util/shape.hpp"

namespace pcmpc::tube {

/// The box W of a designer's `disturbance` option (a Parent's model-error bound W^P), its sizes
/// checked against n, or nothing when the option is absent. Pointers are relative to the options.
inline std::optional<sets::Polytope> disturbanceOption(const std::optional<plugin::BoxOption>& box, Eigen::Index n) {
  if (!box) return std::nullopt;
  return sets::Polytope::box(sizedAt(box->lower, "/disturbance/lower", n), sizedAt(box->upper, "/disturbance/upper", n));
}

}  // namespace pcmpc::tube
