#pragma once
// Tube designers (plugin family "tube_designer") produce a level's tube cross section E.
#include <Eigen/Core>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "plugin/family.hpp"
#include "sets/polytope.hpp"

namespace pcmpc::tube {

/// What a designer may use: the level's prediction model (A, B), its ancillary gain K
/// (A + B K Schur), and the disturbance the level must reject (the system's W for the Child).
struct TubeContext {
  Eigen::MatrixXd A, B, K;
  sets::Polytope W;
};

struct Tube {
  sets::Polytope polytope;                    ///< explicit E (halfspaces), used in constraints
  std::shared_ptr<const sets::SupportSet> support;  ///< used for tightening (may be tighter than `polytope`)
  nlohmann::json report;                      ///< what the designer wants to tell (s, alpha, facets, ...)
};

class TubeDesigner {
 public:
  static constexpr plugin::Family kPluginFamily = plugin::Family::TubeDesigner;
  virtual ~TubeDesigner() = default;
  virtual std::string name() const = 0;
  virtual Tube design(const TubeContext& ctx) const = 0;
};

}  // namespace pcmpc::tube
