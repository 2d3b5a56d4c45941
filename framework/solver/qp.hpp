#pragma once
// Dense convex QPs:  min 1/2 x'Hx + g'x  s.t.  Aeq x = beq,  Ain x <= bin.
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "plugin/family.hpp"
#include <vector>

namespace pcmpc::solver {

/// Optional structure of a problem's inequality rows (DESIGN section 8): the product Ain x of every
/// row, computed faster than the dense product (a level's rows through its stages, 2 k instead of
/// 21 k multiply-adds for case study 1's Parent). A solver may call it in place of Ain * x.
class RowProduct {
 public:
  virtual ~RowProduct() = default;
  /// out = Ain x, every row (out has Ain.rows() entries; round-off aside, equal to the dense
  /// product); x and out do not overlap; allocates nothing. dense-active-set checks it against Ain
  /// once per QpProblem::matricesId (at prepare, or at the first solve of a problem not prepared).
  virtual void multiply(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> out) = 0;
};

struct QpProblem {
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  Eigen::MatrixXd Aeq;
  Eigen::VectorXd beq;
  Eigen::MatrixXd Ain;
  Eigen::VectorXd bin;
  /// Set-up hint (DESIGN section 8): nonzero when H, Aeq and Ain equal those of every earlier
  /// problem with the same id (only g, beq and bin differ), so that a solver may keep what it derives
  /// from them (a factorisation, the row norms). 0, the default: no such promise.
  std::uint64_t matricesId = 0;
  /// Set-up hint: Ain x through the rows' structure (not owned; nullptr, the default: none). Its
  /// owner keeps it alive, and equal to Ain, for as long as it hands out the problem.
  RowProduct* rowProduct = nullptr;
  Eigen::Index numVariables() const { return H.rows(); }
};

enum class QpStatus { Optimal, Infeasible, IterationLimit, TimeLimit, NumericalFailure };
const char* toString(QpStatus s);

struct QpSolution {
  QpStatus status = QpStatus::NumericalFailure;
  Eigen::VectorXd x;
  double objective = 0.0;
  Eigen::VectorXd lambdaEq;   ///< multipliers of Aeq x = beq
  Eigen::VectorXd lambdaIn;   ///< multipliers (>= 0) of Ain x <= bin
  std::vector<int> activeSet; ///< indices into Ain of the active inequalities
  int iterations = 0;
  bool ok() const { return status == QpStatus::Optimal; }
};

struct QpWarmStart {
  std::vector<int> activeSet;  ///< inequalities to try first (e.g. the previous solve's)
};

class StagedQpSolver;  // solver/ocp_qp.hpp

/// One instance serves one thread: a solver keeps per-solve memory (factorisations, faces,
/// buffers), and each level of each Monte Carlo replica makes its own (LevelSpec::makeQp).
class QpSolver {
 public:
  static constexpr plugin::Family kPluginFamily = plugin::Family::QpSolver;
  virtual ~QpSolver() = default;
  virtual std::string name() const = 0;
  virtual QpSolution solve(const QpProblem& p, const QpWarmStart* warm = nullptr) = 0;
  /// The same solve into `out`, whose buffers are reused (DESIGN section 8: a solver that
  /// overrides this allocates nothing once the sizes have been seen). Default: out = solve(p, warm).
  virtual void solveInto(const QpProblem& p, const QpWarmStart* warm, QpSolution& out) { out = solve(p, warm); }
  /// The solver's stage-structured interface (solver/ocp_qp.hpp) when it exploits the stages of a
  /// level's problem directly; nullptr (the default) when it takes condensed dense QPs only.
  virtual StagedQpSolver* staged() { return nullptr; }
  /// Set-up (DESIGN section 8): a Hessian that solves will use, given before the first of them so
  /// that a solver that factorises it can do so now, outside the control loop. Default: nothing.
  virtual void prepare(const Eigen::MatrixXd& H) { (void)H; }
  /// The same for a whole problem that solves will use with other g, beq and bin (its
  /// QpProblem::matricesId set): a solver may also derive what it needs from its rows now.
  /// Default: prepare(p.H).
  virtual void prepare(const QpProblem& p) { prepare(p.H); }
  /// Hessian factorisations done so far, by prepare and by the solves (diagnostics: a loop whose
  /// Hessians were prepared adds none); -1 when the solver does not count them.
  virtual long factorizations() const { return -1; }
  /// Whether the solver keeps what it derives from a problem's matrices under QpProblem::
  /// matricesId (a linear level then hands it, once warm, its set-up's problem with every row,
  /// whose matrices never change). Default: false (the level gives the rows that can be active).
  virtual bool keepsMatrices() const { return false; }
  /// Forget what earlier solves leave for later ones (dense-active-set: each problem's last face,
  /// where its next warm start begins), so that the solves that follow give, to the last bit, the
  /// answers of a solver just made. A controller's reset calls it: a replayed Monte Carlo run then
  /// equals the campaign's, whatever ran before it. Default: nothing (a solver that keeps no such state).
  virtual void reset() {}
  /// Deadline mode: a wall-clock budget in seconds for the solves that follow (0: none), on top
  /// of the plugin's own time_limit option (the smaller one holds); a solve that runs out of it
  /// ends with QpStatus::TimeLimit. Returns false when the solver cannot honour a budget.
  virtual bool setTimeLimit(double seconds) {
    (void)seconds;
    return false;
  }
};

/// The time limit in force for a plugin option and a deadline budget (0 means none for both).
inline double combinedTimeLimit(double option, double budget) {
  if (option > 0 && budget > 0) return option < budget ? option : budget;
  return option > budget ? option : budget;
}

/// Largest violation of the KKT conditions (stationarity, primal and dual feasibility,
/// complementarity), each scaled to be comparable; used to check any solver's answer.
double kktResidual(const QpProblem& p, const QpSolution& s);
/// The same with caller-owned buffers (no allocation once they have the problem's sizes).
struct KktWorkspace {
  Eigen::VectorXd r, Hx, slackEq, slack, rowNorm;
};
double kktResidual(const QpProblem& p, const QpSolution& s, KktWorkspace& w);
/// Throws ShapeError naming the offending matrix when the problem's shapes disagree.
void checkShapes(const QpProblem& p);

}  // namespace pcmpc::solver
