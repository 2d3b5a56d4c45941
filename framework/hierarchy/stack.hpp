#pragma once
// The layer stack: Parent levels over one Child, with phases and a secondary controller.
// A conventional tube MPC is a stack with one level (the top) and no secondary.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hierarchy/level.hpp"

namespace pcmpc::hierarchy {

struct LevelStats {
  std::string name;
  int solves = 0, infeasible = 0, fallbacks = 0, tubeViolations = 0;
  double maxWarmStartViolation = -std::numeric_limits<double>::infinity();
  std::vector<double> solveMs;
  std::vector<double> iterations;  ///< solver iterations per solve
};

struct StepRecord {
  long k = 0;
  std::string phase;         ///< "P2", "P1", ... (number of active parents) or "secondary" / "tmpc"
  Eigen::VectorXd u, z;      ///< applied input, the Child's (or secondary's) nominal state
  std::vector<Eigen::VectorXd> parentZ;  ///< nominal state of each Parent (index 0 = parent 1), NaN when inactive
  std::vector<double> levelMs;  ///< per level (index 0 = Child), 0 when not solved this step
  double totalMs = 0.0;
  double stageCost = 0.0;    ///< x'Qx + u'Ru of the actual system (filled by the simulation)
};

class StackController {
 public:
  /// levels[0] is the Child, levels.back() the top Parent.
  StackController(std::string name, std::vector<LevelSpec> levels, std::optional<LevelSpec> secondary);
  const std::string& name() const { return name_; }
  void reset();
  StepRecord step(long k, const Eigen::VectorXd& x);

  const std::vector<LevelStats>& stats() const { return stats_; }
  const std::vector<long>& phaseSwitchSteps() const { return switches_; }
  int triggeredResolves() const { return triggered_; }
  /// The nominal state's terminal region of the lowest level (secondary or TMPC): "converged".
  bool nominalInTerminal(const Eigen::VectorXd& z) const;
  /// The actual state within the lowest level's terminal set enlarged by its tube and one
  /// disturbance step (infinity-norm box): the neighbourhood of the target the run should reach.
  bool converged(const Eigen::VectorXd& x, const sets::Polytope& W) const;
  int numLevels() const { return static_cast<int>(levels_.size()); }
  const Level& level(int l) const { return levels_[static_cast<size_t>(l)]; }
  const Level* secondary() const { return secondary_ ? &*secondary_ : nullptr; }
  /// Plans of the levels after the last step (index 0 = Child).
  const std::vector<Plan>& plans() const { return plans_; }

 private:
  std::string name_;
  std::vector<Level> levels_;
  std::optional<Level> secondary_;
  std::vector<Plan> plans_;
  Plan secondaryPlan_;
  std::vector<long> lastSolve_;
  std::vector<LevelStats> stats_;
  std::vector<long> switches_;
  int top_ = 0;
  bool inSecondary_ = false, forceAll_ = false;
  int triggered_ = 0;
};

}  // namespace pcmpc::hierarchy
