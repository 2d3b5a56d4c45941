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
  KktWorkspace w;
  return kktResidual(p, s, w);
}

double kktResidual(const QpProblem& p, const QpSolution& s, KktWorkspace& w) {
  w.Hx.noalias() = p.H * s.x;
  w.r = w.Hx + p.g;
  const double scale = 1.0 + p.g.lpNorm<Eigen::Infinity>() + w.Hx.lpNorm<Eigen::Infinity>();
  double res = 0.0;
  if (p.beq.size()) {
    w.r.noalias() += p.Aeq.transpose() * s.lambdaEq;
    w.slackEq = p.beq;
    w.slackEq.noalias() -= p.Aeq * s.x;
    res = std::max(res, w.slackEq.lpNorm<Eigen::Infinity>() / (1.0 + p.beq.lpNorm<Eigen::Infinity>()));
  }
  if (p.bin.size()) {
    w.r.noalias() += p.Ain.transpose() * s.lambdaIn;
    w.slack = p.bin;
    w.slack.noalias() -= p.Ain * s.x;
    // norms hoisted out of the row loop (column-major Ain: row norms in one pass over the columns)
    w.rowNorm = p.Ain.cwiseAbs().rowwise().maxCoeff();
    const double xNorm = s.x.lpNorm<Eigen::Infinity>(), lamScale = 1.0 + s.lambdaIn.lpNorm<Eigen::Infinity>();
    for (Eigen::Index i = 0; i < w.slack.size(); ++i) {
      const double rowScale = 1.0 + std::abs(p.bin(i)) + w.rowNorm(i) * xNorm;
      res = std::max(res, std::max(0.0, -w.slack(i)) / rowScale);                              // primal
      res = std::max(res, std::max(0.0, -s.lambdaIn(i)));                                       // dual sign
      res = std::max(res, std::abs(s.lambdaIn(i) * w.slack(i)) / (rowScale * lamScale));       // complementarity
    }
  }
  return std::max(res, w.r.lpNorm<Eigen::Infinity>() / scale);
}

}  // namespace pcmpc::solver
