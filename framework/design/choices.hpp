#pragma once
// What a hierarchy is designed from, as typed values: the system, and per level the model, the
// horizons, the gains, the tube designer and the sets asked for. The config loader fills these
// from a JSON file (config/hierarchy.hpp); C++ users and tests fill them directly.
// `pointer` fields name where a choice came from (a JSON pointer such as "/controllers/pc/levels/0"),
// so that design errors point there; leave them empty when there is no file.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hierarchy/level.hpp"
#include "model/model.hpp"
#include "sets/polytope.hpp"
#include "tube/tube_designer.hpp"

namespace pcmpc::design {

/// The plant and the cost: x+ = f(x, u) + w, x in X, u in U, w in W, stage cost |x|_Q^2 + |u|_R^2.
struct System {
  std::shared_ptr<model::Model> model;
  sets::Polytope X, U, W;
  Eigen::MatrixXd Q, R;
};

/// A gain: the matrix K (u = v + K (x - z)), or the weights of an LQR design.
struct Gain {
  std::optional<Eigen::MatrixXd> K;
  Eigen::MatrixXd Q, R;       ///< LQR weights when K is not given
  std::string pointer;        ///< where errors about the gain point
  std::string what = "the gain";  ///< for messages: "the ancillary gain", "the terminal gain"
};

/// Tube "model_error": E is designed for W (+) R, R the box of a sampled model-error bound.
struct ModelErrorOptions {
  int samples = 4000;
  std::uint64_t seed = 1;
  double margin = 1.1;
  int maxIterations = 50;
};

enum class TerminalKind { MaxInvariant, Box, Point, None };

/// One level as chosen (before any set is computed).
struct LevelChoice {
  /// Model, sizes, horizons, blocking, update period, target and steady input (design::steadyInput),
  /// cost, solvers, compensation, deadline and async settings; the design fills K, E, X, V, Kf,
  /// the terminal set and P.
  hierarchy::LevelSpec spec;
  std::string pointer;
  bool isChild = false;      ///< the bottom level (its tube rejects the system's W)
  bool needTerminal = false; ///< a top level
  Eigen::MatrixXd A, B;      ///< design model: the model's (A, B), or its linearisation at the target
  std::shared_ptr<tube::TubeDesigner> designer;
  std::string designerName;
  /// Identity of the designer and its options (equal keys with equal (A, B, K, W) share one design);
  /// empty: the designer object's identity.
  std::string designerKey;
  /// Identity of the level's own model choice (for tubes with a model-error bound).
  std::string modelKey;
  std::optional<ModelErrorOptions> modelError;
  std::optional<Eigen::VectorXd> stateSet, inputSet;  ///< half widths of a smaller state / input set
  TerminalKind terminal = TerminalKind::None;
  bool terminalSymmetric = false;
  int terminalMaxIterations = 500;
  std::optional<Eigen::VectorXd> terminalHalfWidths;  ///< TerminalKind::Box
  Gain ancillary;
  std::optional<Gain> terminalGain;  ///< none: the LQR gain of the level's model for the cost's Q and R
  std::optional<Eigen::MatrixXd> terminalCost;  ///< none: the cost of the terminal gain (Lyapunov)
};

enum class ControllerType { Tmpc, Stack };
enum class Trigger { TubeExit, Paper };

/// A controller: a tube MPC (one level) or a stack (levels Child first, and the secondary).
struct ControllerChoice {
  std::string name;
  ControllerType type = ControllerType::Tmpc;
  std::string pointer;
  std::vector<LevelChoice> levels;  ///< Child first (a tmpc: its one level)
  std::optional<LevelChoice> secondary;
  Trigger trigger = Trigger::TubeExit;
  std::string triggerPointer;
};

}  // namespace pcmpc::design
