#pragma once
// Tube designers (plugin family "tube_designer") produce a level's tube cross section E.
#include <Eigen/Core>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include <optional>

#include "plugin/family.hpp"
#include "sets/polytope.hpp"
#include "tube/certificate.hpp"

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
  /// The disturbance the designer made E robust against when it is not the context's W (e.g. a
  /// Parent's model-error bound W^P given in its options); the certificate is checked against it.
  std::optional<sets::Polytope> disturbance;
  /// Filled by the framework after design (designers need not): A_K E (+) W subset E.
  Certificate certificate;
  /// The certificate holds and the level's error dynamics are the linear ones it was checked for
  /// (a linear model, or a nonlinear one under the compensated ancillary law). When false, the
  /// level's tube guarantees do not hold and `guaranteeNote` says why.
  bool guaranteed = false;
  std::string guaranteeNote;
  /// The framework designed E for W (+) a sampled model-error bound (tube "model_error"), so the
  /// certificate covers the nonlinear error dynamics (up to the sampling).
  bool modelErrorBounded = false;
};

class TubeDesigner {
 public:
  static constexpr plugin::Family kPluginFamily = plugin::Family::TubeDesigner;
  virtual ~TubeDesigner() = default;
  virtual std::string name() const = 0;
  virtual Tube design(const TubeContext& ctx) const = 0;
};

}  // namespace pcmpc::tube
