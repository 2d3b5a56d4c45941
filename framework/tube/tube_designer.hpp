#pragma once
// Tube designers (plugin family "tube_designer") produce a level's tube cross section E.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>

#include "plugin/family.hpp"
#include "sets/polytope.hpp"
#include "tube/certificate.hpp"
#include "tube/guarantee.hpp"

namespace pcmpc::tube {

/// What a designer may use: the level's prediction model (A, B), its ancillary gain K
/// (A + B K Schur), and the disturbance the level must reject (the system's W for the Child).
struct TubeContext {
  Eigen::MatrixXd A, B, K;
  sets::Polytope W;
};

/// One entry of a designer's report: a flag, a count, a number or a text.
using ReportValue = std::variant<bool, long long, double, std::string>;

/// The sampled model-error bound a tube was designed for (Tube::modelErrorBounded).
struct ModelErrorReport {
  bool child = false;   ///< Child: Jacobian deviation over X x U; Parent: difference to the model below
  int samples = 0;
  std::uint64_t seed = 0;
  double margin = 1.0;
  int designs = 0;      ///< designs of E until the bound settled
  Eigen::VectorXd halfWidths;         ///< of the box R added to W
  Eigen::MatrixXd jacobianDeviation;  ///< M >= |J - [A B]| (nonlinear Childs; empty otherwise)
};

/// What a designer and the framework tell about a tube (written to sets.json under "tube").
struct TubeReport {
  /// The designer's own entries (e.g. "designer", "s", "alpha", "facets", "seconds").
  std::map<std::string, ReportValue> entries;
  std::optional<ModelErrorReport> modelError;
  std::string designedFor;  ///< the level the tube was designed for
  std::string sameAs;       ///< set when the tube is another level's design, reused
  void set(const std::string& key, bool v) { entries[key] = v; }
  void set(const std::string& key, int v) { entries[key] = static_cast<long long>(v); }
  void set(const std::string& key, long v) { entries[key] = static_cast<long long>(v); }
  void set(const std::string& key, long long v) { entries[key] = v; }
  void set(const std::string& key, double v) { entries[key] = v; }
  void set(const std::string& key, const char* v) { entries[key] = std::string(v); }
  void set(const std::string& key, std::string v) { entries[key] = std::move(v); }
};

struct Tube {
  sets::Polytope polytope;                    ///< explicit E (halfspaces), used in constraints
  std::shared_ptr<const sets::SupportSet> support;  ///< used for tightening (may be tighter than `polytope`)
  TubeReport report;                          ///< what the designer wants to tell (s, alpha, facets, ...)
  /// The disturbance the designer made E robust against when it is not the context's W (e.g. a
  /// Parent's model-error bound W^P given in its options); the certificate is checked against it.
  std::optional<sets::Polytope> disturbance;
  /// Filled by the framework after design (designers need not): A_K E (+) W subset E.
  Certificate certificate;
  /// How far the level's tube guarantee is proven (tube/guarantee.hpp), filled by the framework:
  /// `certified` when the certificate holds for the error dynamics the level has and every set in
  /// its chain is exact, `sampled` when it rests on a sampled bound (the note says which), `none`
  /// when it does not hold (the note says why).
  GuaranteeState guarantee;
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
