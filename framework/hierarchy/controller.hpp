#pragma once
// What a closed loop needs of a controller: one step (measure x_k, get u_k and the step's record)
// and, after a run, its counts and guarantees. sim::runClosedLoop drives any Controller; a
// StackController (Parent-Child stack or conventional tube MPC) is one.
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "sets/polytope.hpp"
#include "tube/guarantee.hpp"

namespace pcmpc::hierarchy {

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
  /// Asynchronous plans refused at their step: the Child's latest prediction lay outside the new
  /// plan's tube there (Theorem 2's premise checked), so the old plan was kept.
  int asyncRejected = 0;
  double asyncMaxWaitMs = 0.0;  ///< longest wait of an adoption step for the worker (not step latency)
  /// Level 0 (Child, secondary): steps with x_k outside z_{k|k-1} (+) E_0 (Theorem 2's premise).
  /// Level l >= 1: new plans of level l-1 with some step j outside z^l_j (+) E_l (Theorem 1).
  int tubeViolations = 0;
  double maxTubeViolation = 0.0;  ///< largest distance beyond the tube (0 when never outside)
  /// Solves whose returned plan has a residual above kResidualTolerance (level.hpp), and the largest.
  int inaccurateSolves = 0;
  double maxResidual = 0.0;
  double maxWarmStartViolation = -std::numeric_limits<double>::infinity();
  /// Fallbacks whose applied plan violates the level's own constraints (a warm start that is not
  /// feasible: a first solve with no earlier plan, or Theorem 2's premise broken below a failed
  /// Parent): from such a step on, no guarantee of paper Theorems 1-2 holds for the run.
  int fallbacksWithoutGuarantee = 0;
  /// Infeasible problems solved with their tube rows inflated (LevelSpec::inflateOnInfeasible), and
  /// the largest inflation applied: the plan leaves the paper's tube rows by at most that factor.
  int inflatedSolves = 0;
  double maxInflation = 0.0;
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

/// How far a level's tube guarantee is proven (tube/guarantee.hpp: certified, sampled, none).
struct TubeGuarantee {
  std::string level;
  tube::GuaranteeState guarantee;
};

/// A controller in a closed loop.
class Controller {
 public:
  virtual ~Controller() = default;
  virtual const std::string& name() const = 0;
  /// Back to the state before the first step (plans, phases and counts cleared).
  virtual void reset() = 0;
  /// One step at time k from the measured state x: the input to apply is rec.u. `rec`'s buffers
  /// are reused from step to step.
  virtual void step(long k, const Eigen::VectorXd& x, StepRecord& rec) = 0;

  /// Counts since reset, one entry per level (index 0 = Child; a secondary last).
  virtual const std::vector<LevelStats>& stats() const = 0;
  /// Steps at which a phase ended (a Parent dropped, the hand-over to the secondary).
  virtual const std::vector<long>& phaseSwitchSteps() const = 0;
  /// Parent re-solves forced besides the update periods (a tube exit, a failed Child solve).
  virtual int triggeredResolves() const = 0;
  /// Steps at which the hand-over to the secondary was due but its problem was infeasible at x_k.
  virtual int deferredHandovers() const = 0;
  /// The nominal state z in the terminal region of the lowest level (secondary or TMPC).
  virtual bool nominalInTerminal(const Eigen::VectorXd& z) const = 0;
  /// The actual state x within the lowest level's terminal set enlarged by its tube and one
  /// disturbance step of W (infinity-norm box): the neighbourhood of the target a run should reach.
  virtual bool converged(const Eigen::VectorXd& x, const sets::Polytope& W) const = 0;
  /// Why the last step was still in a phase before the last one (a Parent not dropped, no hand-over
  /// to the secondary): how far the nominal of the level below was from the switch set r (+) E,
  /// and whether its own target lies in that set. Empty when the last phase was reached.
  virtual std::string phaseNote() const { return {}; }
  /// Per level (a secondary last): whether its tube guarantee holds.
  virtual std::vector<TubeGuarantee> tubeGuarantees() const = 0;

 protected:
  Controller() = default;
  Controller(const Controller&) = default;
  Controller& operator=(const Controller&) = default;
  Controller(Controller&&) = default;
  Controller& operator=(Controller&&) = default;
};

}  // namespace pcmpc::hierarchy
