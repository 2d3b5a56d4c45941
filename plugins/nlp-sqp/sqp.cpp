#include "sqp.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

namespace pcmpc::plugins {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// l1 norm of the constraint violation at (c, x).
double violation(const VectorXd& c, const VectorXd& x, const VectorXd& gl, const VectorXd& gu, const VectorXd& xl,
                 const VectorXd& xu) {
  double v = 0.0;
  for (Index i = 0; i < c.size(); ++i) v += std::max(0.0, gl(i) - c(i)) + std::max(0.0, c(i) - gu(i));
  for (Index i = 0; i < x.size(); ++i) v += std::max(0.0, xl(i) - x(i)) + std::max(0.0, x(i) - xu(i));
  return v;
}
}  // namespace

solver::NlpResult Sqp::solve(const solver::NlpProblem& p, const solver::NlpWarmStart& warm) {
  solver::NlpResult res;
  solveInto(p, warm, res);
  return res;
}

void Sqp::solveInto(const solver::NlpProblem& p, const solver::NlpWarmStart& warm, solver::NlpResult& res) {
  const auto t0 = std::chrono::steady_clock::now();
  const Index n = p.numVariables(), m = p.numConstraints();
  VectorXd &xl = xl_, &xu = xu_, &gl = gl_, &gu = gu_;  // member buffers: reused by every solve
  p.bounds(xl, xu, gl, gu);
  res.status = solver::NlpStatus::Failed;
  res.iterations = 0;
  VectorXd& x = x_;
  VectorXd& lambda = lambda_;
  if (warm.x.size() == n)
    x = warm.x;
  else
    x.setZero(n);
  if (warm.lambda.size() == m)
    lambda = warm.lambda;
  else
    lambda.setZero(m);
  // no duals given: a cold start, so the previous solve's active set is forgotten as well (a
  // solve then depends only on its problem and warm start, e.g. after a controller reset)
  if (warm.lambda.size() != m) activeSet_.clear();
  VectorXd &c = c_, &grad = grad_, &cTrial = cTrial_;
  c.resize(m);
  grad.resize(n);
  cTrial.resize(m);
  MatrixXd &J = J_, &H = H_;
  J.resize(m, n);
  H.resize(n, n);
  // QP row layout: equalities (gl == gu), then upper and lower inequality rows, then bounds.
  std::vector<Index> &eqRows = eqRows_, &upRows = upRows_, &loRows = loRows_, &xuRows = xuRows_, &xlRows = xlRows_;
  for (auto* v : {&eqRows, &upRows, &loRows, &xuRows, &xlRows}) {
    v->clear();
    v->reserve(static_cast<size_t>(std::max(n, m)));
  }
  for (Index i = 0; i < m; ++i) {
    if (gl(i) == gu(i)) {
      eqRows.push_back(i);
      continue;
    }
    if (std::isfinite(gu(i))) upRows.push_back(i);
    if (std::isfinite(gl(i))) loRows.push_back(i);
  }
  for (Index i = 0; i < n; ++i) {
    if (std::isfinite(xu(i))) xuRows.push_back(i);
    if (std::isfinite(xl(i))) xlRows.push_back(i);
  }
  solver::QpProblem& qp = qp_p_;
  qp.Aeq.resize(static_cast<Index>(eqRows.size()), n);
  qp.beq.resize(static_cast<Index>(eqRows.size()));
  const Index nin = static_cast<Index>(upRows.size() + loRows.size() + xuRows.size() + xlRows.size());
  qp.Ain.resize(nin, n);
  qp.bin.resize(nin);
  double mu = 0.0;  // l1 merit penalty: raised to 1.1 |lambda| + 1e-6 before each line search (an absolute 1 outweighed
                    // small costs: near a target, the second-order violation of full steps rejected them)
  int it = 0;
  bool lastElastic = false;
  int elasticRun = 0;  // consecutive relaxed steps
  res.status = solver::NlpStatus::IterationLimit;
  for (; it < opt_.maxIterations; ++it) {
    if (opt_.timeLimit > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > opt_.timeLimit) {
      res.status = solver::NlpStatus::TimeLimit;
      break;
    }
    p.constraints(x, c);
    p.gradient(x, grad);
    p.jacobian(x, J);
    if (!(c.allFinite() && grad.allFinite() && J.allFinite())) {
      res.status = solver::NlpStatus::Failed;
      break;
    }
    // Hessian: the Lagrangian's (regularised) or the objective's alone
    bool haveH = opt_.exactHessian && p.hessian(x, 1.0, lambda, H);
    if (!haveH) haveH = p.gaussNewtonHessian(x, H) || p.hessian(x, 1.0, VectorXd::Zero(m), H);
    if (!haveH) H.setIdentity();
    Ht_ = H.transpose();
    H = 0.5 * (H + Ht_);
    if (rawH_.rows() == n && rawH_ == H) {
      H = regH_;  // the same Hessian as the last iteration's (Gauss-Newton): its regularisation stands
    } else {
      rawH_ = H;
      double reg = opt_.regularization;
      for (int tries = 0; tries < 30; ++tries) {
        H.diagonal() = rawH_.diagonal().array() + reg;
        if (llt_.compute(H).info() == Eigen::Success) break;
        reg = std::max(10 * reg, 1e-6 * (1.0 + rawH_.diagonal().cwiseAbs().maxCoeff()));
      }
      regH_ = H;
    }
    // QP in the step d: min 1/2 d'Hd + grad'd, linearised constraints
    qp.H = H;
    qp.g = grad;
    for (size_t r = 0; r < eqRows.size(); ++r) {
      qp.Aeq.row(static_cast<Index>(r)) = J.row(eqRows[r]);
      qp.beq(static_cast<Index>(r)) = gl(eqRows[r]) - c(eqRows[r]);
    }
    Index r = 0;
    for (Index i : upRows) {
      qp.Ain.row(r) = J.row(i);
      qp.bin(r++) = gu(i) - c(i);
    }
    for (Index i : loRows) {
      qp.Ain.row(r) = -J.row(i);
      qp.bin(r++) = c(i) - gl(i);
    }
    for (Index i : xuRows) {
      qp.Ain.row(r) = VectorXd::Unit(n, i).transpose();
      qp.bin(r++) = xu(i) - x(i);
    }
    for (Index i : xlRows) {
      qp.Ain.row(r) = -VectorXd::Unit(n, i).transpose();
      qp.bin(r++) = x(i) - xl(i);
    }
    qpws_.activeSet.reserve(static_cast<size_t>(n));
    qpws_.activeSet = activeSet_;
    solver::QpSolution& s = qps_;
    qp_.solveInto(qp, &qpws_, s);
    res.iterations = it + 1;
    bool elastic = false;
    if (s.status == solver::QpStatus::Infeasible && nin > 0) {
      // elastic mode: relax every inequality by one slack t >= 0, penalised by rho t + eps t^2,
      // so that far from the solution the step still moves towards feasibility
      solver::QpProblem& eq = qpElasticProblem_;  // its own solver and buffers: sizes n + 1
      eq.H.setZero(n + 1, n + 1);
      eq.H.topLeftCorner(n, n) = qp.H;
      eq.H(n, n) = 1e-6 * (1.0 + qp.H.diagonal().cwiseAbs().maxCoeff());
      eq.g.resize(n + 1);
      eq.g << qp.g, 1e4 * (1.0 + grad.lpNorm<Eigen::Infinity>());
      eq.Aeq.setZero(qp.Aeq.rows(), n + 1);
      eq.Aeq.leftCols(n) = qp.Aeq;
      eq.beq = qp.beq;
      eq.Ain.setZero(nin + 1, n + 1);
      eq.Ain.topLeftCorner(nin, n) = qp.Ain;
      eq.Ain.block(0, n, nin, 1).setConstant(-1.0);
      eq.Ain(nin, n) = -1.0;  // t >= 0
      eq.bin.resize(nin + 1);
      eq.bin << qp.bin, 0.0;
      solver::QpSolution& se = qpElasticSolution_;
      qpElastic_.solveInto(eq, nullptr, se);
      if (se.ok()) {
        s.status = solver::QpStatus::Optimal;
        s.x = se.x.head(n);
        s.lambdaEq = se.lambdaEq;
        s.lambdaIn = se.lambdaIn.head(nin);
        s.activeSet.clear();
        elastic = se.x(n) > 1e-9;
      }
    }
    lastElastic = elastic;
    elasticRun = elastic ? elasticRun + 1 : 0;
    if (elasticRun > 10) {
      res.status = solver::NlpStatus::Infeasible;  // ten relaxed steps without reaching feasibility
      break;
    }
    if (s.status == solver::QpStatus::Infeasible) {
      res.status = solver::NlpStatus::Infeasible;  // the linearisation admits no step
      break;
    }
    if (!s.ok()) {
      res.status = solver::NlpStatus::Failed;
      break;
    }
    activeSet_.reserve(static_cast<size_t>(n));
    activeSet_ = s.activeSet;
    // multipliers of c in Ipopt's convention (grad f + J' lambda + bound terms = 0)
    VectorXd& lamNew = lamNew_;
    lamNew.setZero(m);
    for (size_t q = 0; q < eqRows.size(); ++q) lamNew(eqRows[q]) = s.lambdaEq(static_cast<Index>(q));
    r = 0;
    for (Index i : upRows) lamNew(i) += s.lambdaIn(r++);
    for (Index i : loRows) lamNew(i) -= s.lambdaIn(r++);
    const VectorXd& d = s.x;
    const double viol = violation(c, x, gl, gu, xl, xu);
    // the penalty exceeds every multiplier of what the merit's violation counts: the constraints'
    // and the variable bounds' (the rows after the constraints' in the QP)
    const Index boundRows = static_cast<Index>(xuRows.size() + xlRows.size());
    const double boundLam = boundRows > 0 ? s.lambdaIn.tail(boundRows).lpNorm<Eigen::Infinity>() : 0.0;
    mu = std::max(mu, 1.1 * std::max(lamNew.lpNorm<Eigen::Infinity>(), boundLam) + 1e-6);
    // convergence: tiny step, feasible (the QP's KKT conditions are those of the NLP at d = 0)
    const double scale = 1.0 + x.lpNorm<Eigen::Infinity>();
    if (elastic && d.lpNorm<Eigen::Infinity>() <= opt_.tolerance * scale) {
      res.status = solver::NlpStatus::Infeasible;  // stuck at a point where even the relaxed step is zero
      break;
    }
    if (!elastic && d.lpNorm<Eigen::Infinity>() <= opt_.tolerance * scale &&
        viol <= opt_.tolerance * (1.0 + c.lpNorm<Eigen::Infinity>())) {
      lambda = lamNew;
      res.status = solver::NlpStatus::Optimal;
      break;
    }
    double alpha = 1.0;
    if (opt_.maxIterations > 1) {
      // backtracking on the l1 merit phi = f + mu * violation (Armijo, sufficient decrease 1e-4)
      const double phi0 = p.objective(x) + mu * viol;
      const double D = grad.dot(d) - mu * viol;
      bool outOfTime = false;
      for (int ls = 0; ls < 30; ++ls) {
        if (ls > 0 && opt_.timeLimit > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > opt_.timeLimit) {
          outOfTime = true;  // deadline mode: the step is not taken (x stays the last accepted point)
          break;
        }
        VectorXd& xt = xt_;
        xt = x + alpha * d;
        p.constraints(xt, cTrial);
        const double phi = p.objective(xt) + mu * violation(cTrial, xt, gl, gu, xl, xu);
        if (std::isfinite(phi) && phi <= phi0 + 1e-4 * alpha * std::min(D, 0.0)) break;
        alpha *= 0.5;
      }
      if (outOfTime) {
        res.status = solver::NlpStatus::TimeLimit;
        break;
      }
    }
    x += alpha * d;
    lambda = (1 - alpha) * lambda + alpha * lamNew;
    if (opt_.maxIterations == 1) {
      // real-time iteration: one QP, full step, accepted; the next solve (warm-started from this
      // plan) continues the Newton-type iteration; an elastic (relaxed) step is not a solution
      res.status = elastic ? solver::NlpStatus::Infeasible : solver::NlpStatus::OneIteration;
      break;
    }
  }
  // out of iterations while only relaxed steps were possible: locally infeasible
  if (res.status == solver::NlpStatus::IterationLimit && lastElastic) res.status = solver::NlpStatus::Infeasible;
  if (res.status == solver::NlpStatus::TimeLimit) {
    // deadline mode: out of time, so no further evaluation (on a CVODES model the Jacobian below
    // costs as much as an iteration); the caller checks a cut solve's iterate itself
    res.primalResidual = res.dualResidual = std::numeric_limits<double>::quiet_NaN();
    res.x = x;
    res.lambda = lambda;
    res.zl.setZero(n);
    res.zu.setZero(n);
    res.objective = p.objective(x);
    return;
  }
  // residuals at the returned point (one more evaluation: the loop may have stepped since)
  p.constraints(x, c);
  p.gradient(x, grad);
  p.jacobian(x, J);
  res.primalResidual = violation(c, x, gl, gu, xl, xu);
  r_ = grad;
  r_.noalias() += J.transpose() * lambda;
  res.dualResidual = r_.lpNorm<Eigen::Infinity>();
  res.x = x;
  res.lambda = lambda;
  res.zl.setZero(n);
  res.zu.setZero(n);
  res.objective = p.objective(x);
}

}  // namespace pcmpc::plugins
