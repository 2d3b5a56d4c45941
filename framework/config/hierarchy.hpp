#pragma once
// JSON hierarchy files -> system, controllers (stacks and tube MPCs) and simulation settings.
// The keys are documented in docs/json-reference.md; every error names its JSON pointer.
#include <memory>
#include <string>
#include <vector>

#include "config/json.hpp"
#include "hierarchy/stack.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "sets/polytope.hpp"

namespace pcmpc::config {

struct System {
  std::shared_ptr<model::Model> model;
  sets::Polytope X, U, W;
  Eigen::MatrixXd Q, R;
  /// For tables and plots: `system.state_names`, `input_names`, `units` (defaults x1.., u1.., "").
  std::vector<std::string> stateNames, inputNames, stateUnits, inputUnits;
};

struct Simulation {
  Eigen::VectorXd x0;
  int steps = 0;
  Json disturbance;  ///< {"kind": ..., "seed": ...}
};

struct ControllerSetup {
  std::string name;
  std::unique_ptr<hierarchy::StackController> controller;
  Json sets;  ///< tubes, tightened sets, terminal sets, checks, ray-shooting distance
};

struct Setup {
  std::shared_ptr<plugin::Registry> registry;
  System system;
  std::vector<ControllerSetup> controllers;
  Simulation simulation;
  std::string outputDirectory;
  std::vector<std::string> warnings;
  std::string baseDirectory;  ///< folder of the config file (relative paths are resolved against it)
};

/// The JSON Schema of a hierarchy file (closed objects: unknown keys are errors).
const Json& hierarchySchema();

/// Validates and builds everything (loads plugins, designs tubes, tightens sets, checks the
/// design conditions). `only` restricts to the named controllers (empty: all).
Setup loadSetup(const Json& cfg, const std::string& baseDirectory, const std::vector<std::string>& only = {});

/// A copy of `s` for another thread: system, simulation and the controllers' read-only design are
/// shared or copied (no set is recomputed); each controller gets fresh solvers and workspaces
/// (StackController::replica). `s.sets` reports are copied. Cheap next to loadSetup.
Setup replicate(const Setup& s);

/// Throws pcmpc::Error when x0 lies outside the feasible region of every controller whose region
/// is known (linear top levels: ray shooting from the origin along x0's direction); the message
/// says how far outside x0 is for each. Controllers with an unknown region (nonlinear top level)
/// make the check pass. Returns one warning per controller that cannot start from x0.
std::vector<std::string> checkInitialState(const Setup& s);

}  // namespace pcmpc::config
