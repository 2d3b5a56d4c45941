#pragma once
// The layer stack: Parent levels over one Child, with phases and a secondary controller.
// A conventional tube MPC is a stack with one level (the top) and no secondary.
#include <Eigen/Core>
#include <algorithm>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hierarchy/level.hpp"

namespace pcmpc::hierarchy {

/// Tolerance of every counted tube exit: a point p counts as outside the tube {c} (+) E when
/// E.distance(p - c) > absolute + relative * max(|p|_inf, |c|_inf) (round-off of p - c scales with
/// the larger of the two); for a plan inside its parent's tube (Theorem 1) the norms are the largest
/// over the plan, since a solved plan's round-off scales with its largest state. Condensed QPs over
/// 100+ steps on states of ~1e4 leave ~5e-5 on active corridor rows, hence the relative part.
struct TubeTolerance {
  double absolute = 1e-7, relative = 1e-8;
  double at(const Eigen::VectorXd& p, const Eigen::VectorXd& c) const {
    return absolute + relative * std::max(p.lpNorm<Eigen::Infinity>(), c.lpNorm<Eigen::Infinity>());
  }
};
inline constexpr TubeTolerance kTubeTolerance{};

struct LevelStats {
  std::string name;
  int solves = 0, infeasible = 0, fallbacks = 0;
  /// Deadline mode: solves cut by the level's deadline_ms, whose candidate was applied (not in
  /// fallbacks, and a Child's does not invoke the Parent: the candidate is feasible).
  int deadlineFallbacks = 0;
  int deadlineIterates = 0;  ///< of these, the solver's last iterate applied (feasible, cheaper than the candidate)
  /// Asynchronous Parent (LevelSpec::asyncDelay): plans adopted at their step; plans late (over
  /// asyncBudgetMs, or not ready with asyncWait off) or failed, whose old plan was kept; in-flight
  /// plans dropped (a forced synchronous re-solve, a phase switch); synchronous solves (the first
  /// plan, forced re-solves, an old plan that no longer covers the Child).
  int asyncAdopted = 0, asyncLate = 0, asyncDropped = 0, asyncSynchronous = 0;
  double asyncMaxWaitMs = 0.0;  ///< longest wait of an adoption step for the worker (not step latency)
  /// Level 0 (Child, secondary): steps with x_k outside z_{k|k-1} (+) E_0 (Theorem 2's premise).
  /// Level l >= 1: new plans of level l-1 with some step j outside z^l_j (+) E_l (Theorem 1).
  int tubeViolations = 0;
  double maxTubeViolation = 0.0;  ///< largest distance beyond the tube (0 when never outside)
  /// Solves whose returned plan has a residual above kResidualTolerance (level.hpp), and the largest.
  int inaccurateSolves = 0;
  double maxResidual = 0.0;
  double maxWarmStartViolation = -std::numeric_limits<double>::infinity();
  std::vector<double> solveMs;
  std::vector<double> iterations;  ///< solver iterations per solve
};

/// What computed a step's input: the Child under active Parents (the paper's phases P_L .. P_1),
/// the Child alone after every Parent was dropped (stacks without a secondary), the secondary, or
/// a one-level tube MPC.
enum class Phase { Parents, Child, Secondary, Tmpc };

struct StepRecord {
  long k = 0;
  Phase phase = Phase::Tmpc;
  int activeParents = 0;     ///< Phase::Parents: how many
  /// "P2", "P1", ... (the number of active Parents), "child", "secondary" or "tmpc" (trajectory.csv)
  std::string phaseName() const;
  Eigen::VectorXd u, z;      ///< applied input, the Child's (or secondary's) nominal state
  std::vector<Eigen::VectorXd> parentZ;  ///< nominal state of each Parent (index 0 = parent 1), NaN when inactive
  std::vector<double> levelMs;  ///< per level (index 0 = Child), 0 when not solved this step
  /// Per level as LevelStats::tubeViolations (index 0 = Child or secondary): the largest distance
  /// beyond the tube found at this step, 0 when inside or not checked.
  std::vector<double> tubeViolation;
  /// The step's computation (ms). With an asynchronous Parent it excludes asyncWaitMs: in a real-time
  /// loop the worker has d sample periods, and in a simulation the adoption step waits for it.
  double totalMs = 0.0;
  double asyncWaitMs = 0.0;
  double stageCost = 0.0;    ///< x'Qx + u'Ru of the actual system (filled by the simulation)
  /// Distance of x_k beyond X and of the commanded u_k (before saturation) beyond U, 0 inside
  /// (filled by the simulation).
  double stateViolation = 0.0, inputViolation = 0.0;
};

/// When the Parents are re-solved besides their update period.
enum class ResolveTrigger {
  TubeExit,  ///< x_k left the Child tube, or the Child's solve failed (pcmpc's default)
  Paper,     ///< paper section C-MPC: x_k outside Z^C_N (+) E^C, the Child's own reach
};

class StackController {
 public:
  /// levels[0] is the Child, levels.back() the top Parent.
  StackController(std::string name, std::vector<LevelSpec> levels, std::optional<LevelSpec> secondary);
  /// The paper's trigger: `childReaches(x)` says whether x lies in Z^C_N (+) E^C (the Child alone
  /// can steer it into its terminal region); checked at every step while a Parent is active.
  void setPaperTrigger(std::function<bool(const Eigen::VectorXd&)> childReaches) {
    trigger_ = ResolveTrigger::Paper;
    childReaches_ = std::move(childReaches);
  }
  ResolveTrigger resolveTrigger() const { return trigger_; }
  const std::string& name() const { return name_; }
  /// An independent controller for another thread (Monte Carlo workers): it shares the read-only
  /// design (sets, tubes, models) and owns fresh solvers and workspaces; it starts reset.
  StackController replica() const;
  void reset();
  StepRecord step(long k, const Eigen::VectorXd& x);
  /// The same into `rec`, whose buffers are reused: with linear levels on a condensed solver that
  /// implements QpSolver::solveInto, a step allocates nothing once the sizes have been seen
  /// (tests/test_allocations.cpp).
  void step(long k, const Eigen::VectorXd& x, StepRecord& rec);

  const std::vector<LevelStats>& stats() const { return stats_; }
  const std::vector<long>& phaseSwitchSteps() const { return switches_; }
  int triggeredResolves() const { return triggered_; }
  /// Steps at which the hand-over to the secondary was due but its problem was infeasible at x_k.
  int deferredHandovers() const { return deferredHandovers_; }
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
  std::vector<LevelRequest> requests_;  ///< per level, reused by every step
  std::vector<LevelResult> results_;
  std::vector<char> due_;
  Eigen::VectorXd scratchZ_, scratchE_;
  Plan secondaryPlan_;
  std::vector<long> lastSolve_;
  std::vector<LevelStats> stats_;
  std::vector<long> switches_;
  int top_ = 0;
  const LevelRequest& secondaryRequest(long k, const Eigen::VectorXd& x, const Plan& previous);
  LevelRequest secondaryRequest_;
  LevelResult secondaryResult_;
  ResolveTrigger trigger_ = ResolveTrigger::TubeExit;
  std::function<bool(const Eigen::VectorXd&)> childReaches_;
  bool inSecondary_ = false, forceAll_ = false, handoverPending_ = false;
  // Asynchronous Parent (DESIGN section 8): the worker thread and its one plan in flight. A copy of
  // the controller gets its own (idle) worker.
  struct AsyncWorker;
  struct AsyncHandle {
    std::unique_ptr<AsyncWorker> worker;
    AsyncHandle();
    ~AsyncHandle();
    AsyncHandle(const AsyncHandle&);
    AsyncHandle& operator=(const AsyncHandle&);
    AsyncHandle(AsyncHandle&&) noexcept;
    AsyncHandle& operator=(AsyncHandle&&) noexcept;
  };
  AsyncHandle async_;
  bool asyncMode() const { return levels_.size() == 2 && levels_[1].spec().asyncDelay > 0; }
  void dropAsync();  ///< waits for a plan in flight and drops it
  double adoptAsync(long k);  ///< the plan due at k, if any; returns the wait in ms
  void launchAsync(long k);
  int triggered_ = 0, deferredHandovers_ = 0;
};

}  // namespace pcmpc::hierarchy
