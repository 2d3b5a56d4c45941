#pragma once
// Dense smooth NLPs:  min f(x)  s.t.  gl <= c(x) <= gu,  xl <= x <= xu.
// Dense derivatives are enough for the short-horizon problems of a Child level.
#include <Eigen/Core>
#include <limits>
#include <string>

#include "plugin/family.hpp"

namespace pcmpc::solver {

class NlpProblem {
 public:
  virtual ~NlpProblem() = default;
  virtual Eigen::Index numVariables() const = 0;
  virtual Eigen::Index numConstraints() const = 0;
  virtual void bounds(Eigen::VectorXd& xl, Eigen::VectorXd& xu, Eigen::VectorXd& gl, Eigen::VectorXd& gu) const = 0;
  virtual double objective(const Eigen::VectorXd& x) const = 0;
  virtual void gradient(const Eigen::VectorXd& x, Eigen::VectorXd& grad) const = 0;
  virtual void constraints(const Eigen::VectorXd& x, Eigen::VectorXd& c) const = 0;
  /// Dense Jacobian (numConstraints x numVariables).
  virtual void jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const = 0;
  /// Hessian of sigma f + sum lambda_i c_i (dense, symmetric). Returns false when not provided.
  virtual bool hessian(const Eigen::VectorXd& x, double sigma, const Eigen::VectorXd& lambda, Eigen::MatrixXd& Hess) const {
    (void)x, (void)sigma, (void)lambda, (void)Hess;
    return false;
  }
  /// Gauss-Newton Hessian of the objective (for least-squares costs). Returns false when not provided.
  virtual bool gaussNewtonHessian(const Eigen::VectorXd& x, Eigen::MatrixXd& Hess) const {
    (void)x, (void)Hess;
    return false;
  }
};

/// OneIteration: a real-time iteration (one Newton-type step, accepted without a convergence
/// test); the residuals in NlpResult say how far from a KKT point it is.
enum class NlpStatus { Optimal, OneIteration, Infeasible, IterationLimit, TimeLimit, Failed };
const char* toString(NlpStatus s);

struct NlpResult {
  NlpStatus status = NlpStatus::Failed;
  Eigen::VectorXd x;
  Eigen::VectorXd lambda;  ///< constraint multipliers
  Eigen::VectorXd zl, zu;  ///< bound multipliers
  double objective = 0.0;
  int iterations = 0;
  /// At the returned x: largest violation of the constraints and bounds, and the infinity norm
  /// of the Lagrangian's gradient (grad f + J' lambda, bound multipliers included where known).
  /// NaN when the solver does not report them.
  double primalResidual = std::numeric_limits<double>::quiet_NaN();
  double dualResidual = std::numeric_limits<double>::quiet_NaN();
  /// The plan may be used: converged, or a real-time iteration by design.
  bool ok() const { return status == NlpStatus::Optimal || status == NlpStatus::OneIteration; }
};

struct NlpWarmStart {
  Eigen::VectorXd x;
  Eigen::VectorXd lambda, zl, zu;  ///< empty when only a primal guess is known
};

class NlpSolver {
 public:
  static constexpr plugin::Family kPluginFamily = plugin::Family::NlpSolver;
  virtual ~NlpSolver() = default;
  virtual std::string name() const = 0;
  virtual NlpResult solve(const NlpProblem& p, const NlpWarmStart& warm) = 0;
  /// The same solve into `out`, whose buffers are reused (a solver that overrides this allocates
  /// nothing once the sizes have been seen). Default: out = solve(p, warm).
  virtual void solveInto(const NlpProblem& p, const NlpWarmStart& warm, NlpResult& out) { out = solve(p, warm); }
  /// Deadline mode, as QpSolver::setTimeLimit: the solve ends with NlpStatus::TimeLimit.
  virtual bool setTimeLimit(double seconds) {
    (void)seconds;
    return false;
  }
};

}  // namespace pcmpc::solver
