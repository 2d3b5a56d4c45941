#pragma once
// What a design reports: per level the gains, the tube (its designer's report and certificate),
// the tightened and terminal sets, the hand-over check, and per controller its feasible region
// along x0. io/report_json.hpp writes it as the "sets" of sets.json.
#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tube/tube_designer.hpp"

namespace pcmpc::design {

/// A set's bounding box and facet count (an empty set: `empty`).
struct Box {
  bool empty = false;
  Eigen::VectorXd lower, upper;
  Eigen::Index facets = 0;
};

/// paper eq. (EP_stability): r (+) E inside the controllable set of the controller that takes over.
struct EpStability {
  std::string checkedAgainst;
  int horizon = 0;
  bool shown = false;
  std::string reason;            ///< why it is not shown
  Eigen::Index verticesChecked = -1;  ///< -1: the vertices were not checked
  Eigen::Index verticesSteerable = 0;
  std::vector<Eigen::VectorXd> verticesNotSteerable;
};

struct LevelReport {
  std::string name, model;
  bool linear = true;
  int horizon = 0, blocking = 1, updateEvery = 1;
  Eigen::VectorXd target;
  Eigen::MatrixXd K, Kf, P;
  tube::Tube tube;
  Box tubeBox;
  Eigen::VectorXd maxAbsE, maxAbsKe;  ///< supports of E along +-e_i, of K E along K's rows
  Eigen::MatrixXd tubeVertices;       ///< 2-D tubes: ordered vertices, one per row (else 0 rows)
  /// More than 2 states: outer polygons of E's projection on coordinates (i, j), key "i,j".
  std::map<std::string, Eigen::MatrixXd> tubeProjections;
  Box tightenedState, tightenedInput;
  std::optional<Eigen::VectorXd> compensationInputBound;  ///< compensated law: sampled max |u - v|
  std::optional<Box> terminalBox;
  Eigen::MatrixXd terminalVertices;
  std::optional<EpStability> epStability;
};

/// Largest t with t d feasible for the top level (d: x0's direction), from ray shooting.
struct RayDistance {
  Eigen::VectorXd direction;
  double distance = 0.0;  ///< the far end of the feasible part of the ray (0 when none is feasible)
  double nearest = 0.0;   ///< its near end (0 when the origin is feasible)
  bool feasibleAtOrigin = false;
  double x0Distance = 0.0;
  bool x0Feasible = false;
};

struct ControllerReport {
  std::string controller;
  std::string type;  ///< "tmpc" or "stack"
  std::vector<LevelReport> levels;  ///< top level first
  std::optional<LevelReport> secondary;
  std::optional<RayDistance> ray;   ///< linear top levels
  std::optional<Eigen::MatrixXd> controllableVertices, childControllableVertices;  ///< 2-D, for plots
  std::string resolveTrigger;       ///< stacks: "tube-exit" or "paper"
};

}  // namespace pcmpc::design
