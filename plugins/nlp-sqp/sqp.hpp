#pragma once
// Sequential quadratic programming for dense NLPs  min f(x)  s.t.  gl <= c(x) <= gu, xl <= x <= xu,
// with QP subproblems solved by the Goldfarb-Idnani dual active-set method (warm-started from the
// previous active set), Gauss-Newton or regularised exact Hessians, and an l1-merit line search.
#include <chrono>
#include <vector>

#include "goldfarb_idnani.hpp"  // pcmpc_goldfarb_idnani (plugins/qp-dense-active-set)
#include "solver/nlp.hpp"

namespace pcmpc::plugins {

/// The plugin's defaults are in plugin.cpp's option list (the one declaration).
struct SqpOptions {
  int maxIterations;       ///< 1 = real-time iteration (one QP, full step)
  double tolerance;        ///< KKT tolerance (stationarity and feasibility, scaled)
  double timeLimit;        ///< seconds, 0 = none
  bool exactHessian;       ///< false: the objective's Hessian only (Gauss-Newton for quadratic costs)
  double regularization;   ///< added to the Hessian's diagonal (more until it is positive definite)
};

/// The "sqp" NLP solver.
class Sqp final : public solver::NlpSolver {
 public:
  explicit Sqp(const SqpOptions& o)
      : opt_(o), qp_({2000, 1e-10, 0.0, 1e-5, 1}), qpElastic_({2000, 1e-10, 0.0, 1e-5, 1}), optionTimeLimit_(o.timeLimit) {}
  std::string name() const override { return "sqp"; }
  /// A deadline budget in seconds (0: none) on top of the options' time limit.
  bool setTimeLimit(double seconds) override {
    opt_.timeLimit = solver::combinedTimeLimit(optionTimeLimit_, seconds);
    return true;
  }
  solver::NlpResult solve(const solver::NlpProblem& p, const solver::NlpWarmStart& warm) override;
  /// The same into `res` (every buffer reused: no allocation once the sizes have been seen, unless
  /// the QP needs its elastic relaxation).
  void solveInto(const solver::NlpProblem& p, const solver::NlpWarmStart& warm, solver::NlpResult& res) override;

 private:
  SqpOptions opt_;
  GoldfarbIdnani qp_;
  GoldfarbIdnani qpElastic_;  ///< the elastic relaxation (one more variable: its own buffers)
  std::vector<int> activeSet_;  // previous QP's active set (warm start across solves)
  // the last Hessian before and after its regularisation (a Gauss-Newton Hessian is the same at
  // every iteration and solve: its positive-definiteness check is done once)
  Eigen::MatrixXd rawH_, regH_;
  // the solve's workspace
  Eigen::VectorXd xl_, xu_, gl_, gu_, x_, lambda_, c_, grad_, cTrial_, lamNew_, xt_, r_;
  Eigen::MatrixXd J_, H_, Ht_;
  std::vector<Eigen::Index> eqRows_, upRows_, loRows_, xuRows_, xlRows_;
  solver::QpProblem qp_p_;
  solver::QpSolution qps_;
  solver::QpWarmStart qpws_;
  solver::QpProblem qpElasticProblem_;
  solver::QpSolution qpElasticSolution_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  double optionTimeLimit_ = 0.0;
};

}  // namespace pcmpc::plugins
