#include "solver/qp.hpp"
#include "solver/nlp.hpp"

#include <cmath>

#include "util/shape.hpp"

namespace pcmpc::solver {

const char* toString(QpStatus s) {
  switch (s) {
    case QpStatus::Optimal: return "optimal";
    case QpStatus::Infeasible: return "infeasible";
    case QpStatus::IterationLimit: return "iteration limit";
    case QpStatus::TimeLimit: return "time limit";
    case QpStatus::NumericalFailure: return "numerical failure";
  }
  return "?";
}

const char* toString(NlpStatus s) {
  switch (s) {
    case NlpStatus::Optimal: return "optimal";
    case NlpStatus::OneIteration: return "one iteration (real-time iteration, convergence not tested)";
    case NlpStatus::Infeasible: return "infeasible";
    case NlpStatus::IterationLimit: return "iteration limit";
    case NlpStatus::TimeLimit: return "time limit";
    case NlpStatus::Failed: return "failed";
  }
  return "?";
}

void checkShapes(const QpProblem& p) {
  const Eigen::Index n = p.H.rows();
  requireShape(p.H, n, n, "QP Hessian H");
  requireSize(p.g, n, "QP gradient g");
  if (p.Aeq.size() || p.beq.size()) {
    requireShape(p.Aeq, p.beq.size(), n, "QP equality matrix Aeq");
  }
  if (p.Ain.size() || p.bin.size()) {
    requireShape(p.Ain, p.bin.size(), n, "QP inequality matrix Ain");
  }
}

double kktResidual(const QpProblem& p, const QpSolution& s) {
  const Eigen::Index n = p.H.rows();
  Eigen::VectorXd r = p.H * s.x + p.g;
  double scale = 1.0 + p.g.lpNorm<Eigen::Infinity>() + (p.H * s.x).lpNorm<Eigen::Infinity>();
  double res = 0.0;
  if (p.beq.size()) {
    r += p.Aeq.transpose() * s.lambdaEq;
    res = std::max(res, (p.Aeq * s.x - p.beq).lpNorm<Eigen::Infinity>() / (1.0 + p.beq.lpNorm<Eigen::Infinity>()));
  }
  if (p.bin.size()) {
    r += p.Ain.transpose() * s.lambdaIn;
    const Eigen::VectorXd slack = p.bin - p.Ain * s.x;
    // norms hoisted out of the row loop (column-major Ain: row norms in one pass over the columns)
    const Eigen::VectorXd rowNorm = p.Ain.cwiseAbs().rowwise().maxCoeff();
    const double xNorm = s.x.lpNorm<Eigen::Infinity>(), lamScale = 1.0 + s.lambdaIn.lpNorm<Eigen::Infinity>();
    for (Eigen::Index i = 0; i < slack.size(); ++i) {
      const double rowScale = 1.0 + std::abs(p.bin(i)) + rowNorm(i) * xNorm;
      res = std::max(res, std::max(0.0, -slack(i)) / rowScale);                              // primal
      res = std::max(res, std::max(0.0, -s.lambdaIn(i)));                                     // dual sign
      res = std::max(res, std::abs(s.lambdaIn(i) * slack(i)) / (rowScale * lamScale));       // complementarity
    }
  }
  (void)n;
  return std::max(res, r.lpNorm<Eigen::Infinity>() / scale);
}

}  // namespace pcmpc::solver
