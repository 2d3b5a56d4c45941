#pragma once
// JSON hierarchy files -> system, controllers (stacks and tube MPCs) and simulation settings.
// The keys are documented in docs/json-reference.md; every error names its JSON pointer.
#include <memory>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "json/json.hpp"
#include "design/choices.hpp"
#include "design/report.hpp"
#include "hierarchy/stack.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "sets/polytope.hpp"
#include "sim/disturbance.hpp"

namespace pcmpc::config {

using json::Json;

/// The plant, its sets and the cost (design::System), with names and units.
struct System : design::System {
  /// For tables and plots: `system.state_names`, `input_names`, `units` (defaults x1.., u1.., "").
  std::vector<std::string> stateNames, inputNames, stateUnits, inputUnits;
};

struct Simulation {
  Eigen::VectorXd x0;
  /// /simulation/x0_region: Monte Carlo runs start at uniform points of this box (lower, upper)
  /// instead of x0 (campaign::runStart); none: every run starts at x0.
  std::optional<std::pair<Eigen::VectorXd, Eigen::VectorXd>> x0Region;
  int steps = 0;
  sim::DisturbanceSpec disturbance;  ///< /simulation/disturbance
};

struct ControllerSetup {
  std::string name;
  std::unique_ptr<hierarchy::StackController> controller;
  /// Tubes, tightened sets, terminal sets, checks, ray-shooting distance (io::toJson writes it to sets.json).
  design::ControllerReport report;
};

struct Setup {
  std::shared_ptr<plugin::Registry> registry;
  System system;
  std::vector<ControllerSetup> controllers;
  Simulation simulation;
  std::string outputDirectory;
  std::vector<std::string> warnings;
  std::string baseDirectory;  ///< folder of the config file (relative paths are resolved against it)
  /// "reference": published timings to compare with (`pcmpc bench` prints the ratios); {} when absent.
  Json reference;
};

/// The JSON Schema of a hierarchy file (closed objects: unknown keys are errors).
const Json& hierarchySchema();

/// How a hierarchy file may reach plugins. A file's `plugin_paths` are folders next to a file that
/// may come from anyone: they are searched (before $PCMPC_PLUGIN_PATH and the installed folders)
/// only when the user allows it; otherwise they are ignored with a start-up warning that names
/// them, and nothing in them is loaded.
struct LoadOptions {
  /// `--allow-file-plugin-paths`, `pcmpc.load(..., allow_file_plugin_paths=True)`; the environment
  /// variable PCMPC_ALLOW_FILE_PLUGIN_PATHS=1 allows them too (filePluginPathsAllowed).
  bool allowFilePluginPaths = false;
  /// checkHierarchy only (`validate --no-sets`): load no library outside the installed plugin
  /// folders (plugin::Registry::loadOnlyInstalled). A plugin found first elsewhere is checked to
  /// exist, not loaded; what needs it is not checked, and CheckResult::notes say so.
  bool loadOnlyInstalled = false;
};
/// Whether a file's plugin_paths are searched: the option, or PCMPC_ALLOW_FILE_PLUGIN_PATHS=1.
bool filePluginPathsAllowed(const LoadOptions& options);

/// Validates and builds everything (loads plugins, designs tubes, tightens sets, checks the
/// design conditions). `only` restricts to the named controllers (empty: all). Every check of
/// checkHierarchy runs first, for every controller, before the first set is computed.
Setup loadSetup(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only = {},
                const LoadOptions& options = {});

/// A copy of `s` for another thread: system, simulation and the controllers' read-only design are
/// shared or copied (no set is recomputed); each controller gets fresh solvers and workspaces
/// (StackController::replica); the design reports are copied. Cheap next to loadSetup.
Setup replicate(const Setup& s);
/// sets.json: per controller its design report (io::toJson), the warnings, x0 and the system's
/// names, units and bounds (keys in docs/json-reference.md, "sets.json").
Json setsReport(const Setup& s);

/// What checkHierarchy checked.
struct CheckResult {
  Eigen::Index nx = 0, nu = 0;           ///< the system model's sizes
  bool linear = false;                   ///< the system model has a linear structure (x+ = A x + B u)
  Eigen::MatrixXd A, B;                  ///< its prediction model at the origin (design::predictionModel)
  std::vector<std::string> controllers;  ///< the controllers checked, in the order loadSetup builds them (by name)
  /// The start-up warnings known without the sets: ignored plugin_paths, plugins that shadow installed ones.
  std::vector<std::string> warnings;
  /// What was not checked because a plugin was not loaded (LoadOptions::loadOnlyInstalled).
  std::vector<std::string> notes;
};

/// Checks a hierarchy file completely except for the set computations, much faster than
/// loadSetup (no tube is designed, no set tightened, no LP or QP solved): the schema, every typed
/// read (matrix shapes and vector sizes against the model's nx and nu, finite numbers, bounds
/// lower <= upper, half widths >= 0, horizons, blocking, update periods and their nesting, names
/// and units, level roles, the secondary's keys, the re-solve trigger), the model plugins
/// (created: their options are checked), the target's steady state, the ancillary and terminal
/// gains (a matrix K: its shape, and A + B K must be Schur; an LQR design: the shapes of Q and R, R
/// positive definite), and the solver and tube designer plugins' options against their schemas.
/// loadSetup runs exactly these checks before it designs or builds anything, so an error found
/// here is the error loadSetup reports for the same file.
/// Not checked (the designs): the LQR gains (a Riccati equation each), the tube design (and
/// designer options whose size depends on the model, e.g. box half widths), its certificate, the
/// tightened, terminal and input sets, the compensation check (samples the model over the state
/// set), EP_stability, x0's feasibility. With options.loadOnlyInstalled, a plugin outside the
/// installed folders is not loaded: without the system model only the schema and the controllers'
/// names are checked; without a level's model, that controller is not checked further; without a
/// solver or tube designer, its options are not checked (each said in CheckResult::notes).
CheckResult checkHierarchy(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only = {},
                           const LoadOptions& options = {});

/// Pairs of controllers (a, b), a before b in the file's order, that are the same but for their
/// solvers (every "solver" object set aside, anywhere in them): `pcmpc bench` compares their times.
std::vector<std::pair<std::string, std::string>> solverVariants(const Json& cfg);

/// Throws pcmpc::Error when x0 lies outside the feasible region of every controller whose region
/// is known (linear top levels: ray shooting from the origin along x0's direction); the message
/// says how far outside x0 is for each. Controllers with an unknown region (nonlinear top level)
/// make the check pass. Returns one warning per controller that cannot start from x0.
std::vector<std::string> checkInitialState(const Setup& s);

}  // namespace pcmpc::config
