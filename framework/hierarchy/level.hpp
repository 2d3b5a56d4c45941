#pragma once
// One level of a Parent-Child stack (or a conventional tube MPC, which is a one-level stack).
//
// The level's nominal problem at time k (paper eqs. Parent and Child; ../docs/architecture.md):
//   decision variables z_0 and w (one input per block of `blocking` steps, anchored to absolute time)
//   v_i = w_blk(i)                                     when the level is the top
//   v_i = v^P_i + K_P (z_i - z^P_i) + w_blk(i)         under a parent P (w = Delta v)
//   z_{i+1} = f(z_i, v_i) (nonlinear) or A z_i + B v_i
//   anchor in {z_0} (+) E                              (x_k for the Child, the level below's prediction for a Parent)
//   z_i in X_l (i = 1..N), and v^P_i + w_blk(i) in V_P or w in V_l (top)
//   z_j in {z^P_j} (+) E_P (j = 0..N) under a parent, z_N in Z^f when the top
//   cost  sum_i |z_i - r|_Q^2 + |v_i - v_ss|_R^2 + |z_N - r|_P^2
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "model/model.hpp"
#include "sets/polytope.hpp"
#include "solver/nlp.hpp"
#include "solver/qp.hpp"
#include "tube/tube_designer.hpp"

namespace pcmpc::hierarchy {

/// A level's nominal plan anchored at absolute time k0: z_{k0..k0+N}, v_{k0..k0+N-1}.
struct Plan {
  long k0 = 0;
  Eigen::MatrixXd z;  ///< n x (N+1)
  Eigen::MatrixXd v;  ///< m x N
  bool valid() const { return z.cols() > 0; }
  long lastState() const { return k0 + z.cols() - 1; }
  bool covers(long k, int steps) const { return valid() && k >= k0 && k + steps <= lastState(); }
  Eigen::MatrixXd::ConstColXpr state(long k) const { return z.col(k - k0); }
  Eigen::MatrixXd::ConstColXpr input(long k) const { return v.col(k - k0); }
};

struct LevelSpec {
  std::string name;  ///< e.g. "parent-child/level 1"
  std::shared_ptr<const model::Model> model;
  bool linear = true;
  Eigen::MatrixXd A, B;  ///< prediction model when linear
  int horizon = 1, blocking = 1, updateEvery = 1;
  tube::Tube tube;       ///< E_l
  Eigen::MatrixXd K;     ///< ancillary gain of this level (u = v + K (x - z))
  /// Matched-nonlinearity compensation in the ancillary law: u = v + K (x - z) - Bpinv (g(x) - g(z)),
  /// g(x) = f(x, 0) - Ac x, so that x - z evolves as (Ac + B K) e + w for input-affine models whose
  /// nonlinearity lies in the range of B (checked by the design, design::Designer).
  bool compensate = false;
  Eigen::MatrixXd Ac, Bpinv;
  Eigen::MatrixXd Kf;    ///< terminal gain (terminal set, terminal cost, warm-start tails)
  Eigen::VectorXd target, vss;  ///< r and the steady input at r
  sets::Polytope X;      ///< tightened state set X_l
  /// Also z_0 in X_l (paper eq. state constrains z_1..z_N only). Set for tubes with a sampled
  /// model-error bound: the bound holds along the segment from z_0 to x, which then lies in X.
  bool initialStateInX = false;
  sets::Polytope V;      ///< tightened nominal input set V_l
  std::optional<sets::Polytope> terminal;  ///< Z^f, used when the level is the top
  Eigen::MatrixXd Q, R, P;
  std::shared_ptr<solver::QpSolver> qp;
  /// Condensed QPs above kScreenAboveRows rows are solved by constraint generation (exact).
  bool rowScreening = true;
  /// Deadline mode: wall-clock budget of one solve in ms (build, candidate and solve), 0 for none.
  double deadlineMs = 0.0;
  /// A problem the solver finds infeasible is solved again with its tube rows inflated by the
  /// smallest factor that makes it feasible (StackController; "on_infeasible": "inflate"), before
  /// the warm start is applied; false: the warm start at once ("warm-start").
  bool inflateOnInfeasible = true;
  /// Asynchronous Parent (DESIGN section 8; top Parent of a bi-level stack): its solve starts at k on
  /// a worker thread, from its own prediction z^P_{k+d} as a fixed initial state, and its plan is
  /// adopted at k + d. 0: synchronous.
  int asyncDelay = 0;
  /// A plan whose solve took longer than this (ms) is late: not adopted, the old one kept. 0: none.
  double asyncBudgetMs = 0.0;
  /// The adoption step waits for the worker (simulation: deterministic, the wait is not step
  /// latency) or, when false, finds the plan not ready and counts it late (a real-time loop).
  bool asyncWait = true;
  /// Solver "auto": the stage-structured solver taken instead of `qp` when the condensed problem
  /// would be large (useLargeSolver); empty otherwise.
  std::shared_ptr<solver::QpSolver> qpLarge;
  std::shared_ptr<solver::NlpSolver> nlp;
  /// New, independent instances of the same solver plugin with the same options (Level::replica:
  /// a solver keeps per-solve memory, so each thread needs its own). Empty: the level cannot be
  /// replicated.
  std::function<std::shared_ptr<solver::QpSolver>()> makeQp;
  std::function<std::shared_ptr<solver::NlpSolver>()> makeNlp;
  std::function<std::shared_ptr<solver::QpSolver>()> makeQpLarge;
  /// Set by Level's constructor: the identity of this design (set-ups of the levels below key on it).
  std::uint64_t designId = 0;
  // derived by Level's constructor (used to drop QP rows that cannot be active)
  Eigen::VectorXd tubeHalfWidths, vLower, vUpper;
};

/// How the level is asked at time k.
struct LevelRequest {
  long k = 0;
  Eigen::VectorXd anchor;                 ///< must lie in z_0 (+) E_l
  const Plan* parent = nullptr;           ///< plan of the level above (nullptr: the level is the top)
  const LevelSpec* parentSpec = nullptr;  ///< spec of the level above
  Eigen::VectorXd warmStartState;         ///< z_0 of the warm start (the level's own prediction for k)
  const Plan* previous = nullptr;         ///< the level's previous plan (top levels: shifted as warm start)
  /// z_0 = anchor exactly instead of anchor in {z_0} (+) E (an asynchronous Parent's plan starts
  /// from its own earlier prediction; condensed QP levels only).
  bool fixInitialState = false;
  /// The rows that tie the level to what it starts from are built with (1 + tubeInflation) times
  /// their polytope's offsets: under a parent the corridor z_j in z^P_j (+) (1 + a) E_P (paper eq.
  /// state2), as the top level the initial tube anchor in z_0 (+) (1 + a) E (eq. initi). 0: the
  /// paper's problem. Only the right-hand sides change (the set-ups are the same).
  double tubeInflation = 0.0;
};

/// How a level's solve ended (the solver's status, or why there was no solve).
enum class LevelStatus {
  Solved,               ///< the solver reported an optimum
  OneIteration,         ///< a real-time NLP solver did its one iteration (a success)
  Infeasible,           ///< the solver reported the problem infeasible
  IterationLimit,       ///< the solver's iteration cap
  TimeLimit,            ///< the solver ran out of its time (deadline mode: the level's deadline_ms)
  DeadlineBeforeSolve,  ///< deadline mode: no time was left for the solve
  NumericalFailure,     ///< the solver failed otherwise
  ModelFault,           ///< the model could not be evaluated during the solve (LevelResult::fault)
};
/// "optimal", "infeasible", ... as the solvers name them (solver::toString), for messages.
const char* toString(LevelStatus s);

struct LevelResult {
  Plan plan;                     ///< the solution, or the warm start after a fallback
  bool solved = false;           ///< the solver reported success (status Solved or OneIteration)
  bool infeasible = false;       ///< the solver reported the problem infeasible (status Infeasible)
  LevelStatus status = LevelStatus::NumericalFailure;
  std::string fault;             ///< status ModelFault: what the model reported
  /// The status for a message, with the model fault and whether a cut solve's iterate was applied.
  std::string describe() const;
  double solveMs = 0.0;
  int iterations = 0;
  /// A condensed QP level: the rows of the problem given to the solver -- all of the level's rows
  /// (with a solver that keepsMatrices, and no fixed z_0), else those that can be active (DESIGN
  /// section 6), the working set under constraint generation; 0 for other levels.
  Eigen::Index qpRows = 0;
  double warmStartViolation = 0.0;  ///< largest constraint violation of the warm start (Theorem 2: <= 0)
  /// Largest residual of the returned plan: for a QP level max_i |z_{i+1} - A z_i - B v_i|_inf,
  /// for an NLP level the solver's primal residual (dynamics and rows) at its returned point.
  double residual = 0.0;
  double kktResidual = std::numeric_limits<double>::quiet_NaN();  ///< NLP levels: the solver's dual residual
  Plan warmStart;
  /// Deadline mode: the solve ran out of the level's deadline_ms and the candidate (the warm
  /// start) was applied; not counted as a solver failure.
  bool deadlineFallback = false;
  bool deadlineIterate = false;  ///< ... and the solver's last iterate replaced the candidate (feasible, cheaper)
  /// Status OneIteration (a real-time iteration): its point, rolled out through the model, violated a
  /// row, so it was not applied (solved false: the warm start is the fallback).
  bool oneIterationRefused = false;
  /// The plan solves the problem with its tube rows inflated by this factor (LevelRequest::
  /// tubeInflation; StackController's fallback for an infeasible problem), 0 for the paper's problem.
  double inflation = 0.0;
};

/// Solver "auto" takes the stage-structured solver when the condensed QP would have more than
/// kSparseAboveVariables variables, or more than kSparseAboveRows rows while the level does not
/// screen its rows (measured: docs/results.md, "QP solvers"; 48 variables before the dense
/// solver's hot start and its product through the stages).
inline constexpr long kSparseAboveVariables = 250;
inline constexpr long kSparseAboveRows = 4000;
inline bool useLargeSolver(long condensedVariables, long rows, bool rowScreening) {
  return condensedVariables > kSparseAboveVariables || (!rowScreening && rows > kSparseAboveRows);
}
/// A condensed QP with more rows than this is solved by constraint generation when the level's
/// rowScreening is on: a working set of rows, grown by the violated ones until none is.
inline constexpr long kScreenAboveRows = 2000;

/// A returned plan counts as inaccurate when LevelResult::residual exceeds
/// kResidualTolerance * (1 + |z|_inf) (e.g. a real-time SQP iteration far from convergence).
inline constexpr double kResidualTolerance = 1e-6;
/// An applied fallback plan whose largest row violation (LevelResult::warmStartViolation) exceeds
/// kWarmStartTolerance * (1 + |z|_inf) is not feasible: the run's guarantees are lost at that step
/// (LevelStats::fallbacksWithoutGuarantee).
inline constexpr double kWarmStartTolerance = 1e-6;

/// Builds, solves (QP or NLP) and checks one level's problem. Not thread-safe (workspace).
class Level {
 public:
  explicit Level(LevelSpec spec);
  const LevelSpec& spec() const { return spec_; }
  /// An independent copy for another thread: the same read-only design (sets, tubes, gains,
  /// model), fresh solver instances and workspaces, no warm-start memory.
  Level replica() const;
  LevelResult solve(const LevelRequest& req);
  /// The same into `res`, whose buffers are reused: a linear level on a condensed solver that
  /// implements QpSolver::solveInto allocates nothing once the sizes have been seen.
  void solve(const LevelRequest& req, LevelResult& res);
  /// Set-up once (DESIGN section 8): the condensed QP's matrices for every blocking phase of one
  /// role (top when parentSpec is null, or under that parent's design), before the first step.
  /// Solves set up what they miss on first use; levels on a stage-structured solver keep nothing.
  void prepare(const LevelSpec* parentSpec, bool fixInitialState = false);
  /// The actual input of the ancillary law for nominal (z, v) at the actual state x (paper eq.
  /// ancillary; with the matched compensation when spec().compensate).
  Eigen::VectorXd ancillaryInput(const Eigen::VectorXd& v, const Eigen::VectorXd& x, const Eigen::VectorXd& z);
  /// The same into u (no allocation once u has the input's size; without compensation).
  void ancillaryInput(const Eigen::Ref<const Eigen::VectorXd>& v, const Eigen::VectorXd& x,
                      const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::VectorXd& u);
  /// Forgets the solver warm-start state (active set, multipliers) of earlier solves.
  void reset();
  /// Theorem 2 warm start: the level's own model from warmStartState under the parent's
  /// ancillary law (top level: shifted previous plan, then the terminal gain).
  Plan warmStart(const LevelRequest& req) const;
  void warmStart(const LevelRequest& req, Plan& p) const;  ///< into p (its buffers reused)
  /// Largest violation of the level's constraints by a plan (<= 0 when feasible).
  double violation(const LevelRequest& req, const Plan& plan) const;
  /// The level's cost of a plan (paper eq. cost_fun, with the terminal cost P).
  double planCost(const Plan& plan) const;

  struct Structure;  // the problem's affine structure for one request (defined in level.cpp)

 private:
  /// warmStart, through A and B for a linear level (fast) or the model's calc
  void warmStartWith(const LevelRequest& req, Plan& p, bool fast) const;
  Structure build(const LevelRequest& req, bool dense) const;
  void build(const LevelRequest& req, bool dense, Structure& st) const;  ///< into st (its buffers reused)
  struct Condensed;  // the condensed QP's set-up for one role and blocking phase (level.cpp)
  const Condensed& condensed(const Structure& st, const LevelRequest& req);
  /// whether a warm solve of this request may use the set-up's problem with every row
  bool allRowsApply(const Structure& st, const LevelRequest& req) const;
  LevelSpec spec_;
  Eigen::MatrixXd negTubeH_;  ///< -H_E: the initial-state rows' matrix
  std::vector<std::shared_ptr<const Condensed>> condensed_;  ///< immutable: shared by copies
  std::shared_ptr<const Condensed> uncached_;
  Eigen::Index maxRows_ = 0;  ///< the most rows of any prepared phase (the QP's row buffer is sized once)
  std::vector<Eigen::Index> lastActiveRows_;  ///< constraint generation: active rows (all rows' numbering)
  // Model workspaces (Crocoddyl's model/data split), created on first use and reused by every
  // later solve: for a CVODES model each one is an integrator that is re-initialised per call, not
  // re-created. A copied Level gets its own (empty) workspaces.
  struct Workspace {
    std::unique_ptr<model::ModelData> data;
    model::ModelData& get(const model::Model& m) {
      if (!data) data = m.createData();
      return *data;
    }
    Workspace() = default;
    Workspace(const Workspace&) {}
    Workspace& operator=(const Workspace&) { return *this; }
    Workspace(Workspace&&) = default;
    Workspace& operator=(Workspace&&) = default;
  };
  // The per-solve workspace (problem structure, condensed QP, solution, scratch vectors), kept
  // between solves so that a step reuses its buffers; a copied Level gets its own (empty) one.
  struct Work;
  struct WorkHolder {
    std::unique_ptr<Work> work;
    WorkHolder();
    ~WorkHolder();
    WorkHolder(const WorkHolder&);
    WorkHolder& operator=(const WorkHolder&);
    WorkHolder(WorkHolder&&) noexcept;
    WorkHolder& operator=(WorkHolder&&) noexcept;
  };
  WorkHolder work_;
  mutable Eigen::VectorXd scratchZ_, scratchEn_, scratchV_, scratchDv_, scratchAnc_;  ///< warmStart and ancillaryInput
  Eigen::VectorXd scratchZeroU_, scratchDg_, scratchZc_;  ///< the compensated ancillary law
  bool lastNlpOk_ = false;  ///< lastNlp_ holds the duals of the last (successful) NLP solve
  Workspace ancillary_;                  ///< the compensated ancillary law
  mutable Workspace warm_;               ///< the warm-start simulation (warmStart is const)
  Workspace nlp_, nlpFd_;                ///< the NLP's dynamics and its Hessian's differences
  solver::NlpWarmStart lastNlp_;
};

}  // namespace pcmpc::hierarchy
