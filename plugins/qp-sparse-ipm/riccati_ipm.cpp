#include "riccati_ipm.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <spdlog/spdlog.h>

namespace pcmpc::plugins {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using solver::OcpQp;
using solver::OcpStage;
using solver::QpStatus;

namespace {
inline double infNorm(const VectorXd& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

// Cholesky factor of M, with a small diagonal shift when M is only semidefinite in round-off.
bool cholesky(Eigen::LLT<MatrixXd>& llt, MatrixXd& M) {
  if (M.rows() == 0) return true;
  llt.compute(M);
  if (llt.info() == Eigen::Success) return true;
  const double scale = 1.0 + M.diagonal().cwiseAbs().maxCoeff();
  for (double delta = 1e-12; delta < 1e-5; delta *= 100) {
    M.diagonal().array() += delta * scale;
    llt.compute(M);
    if (llt.info() == Eigen::Success) return true;
  }
  return false;
}
}  // namespace

void RiccatiIpm::allocate(const OcpQp& p) {
  const size_t n = p.stages.size();
  w_.resize(n);
  rows_ = 0;
  for (size_t i = 0; i < n; ++i) {
    const OcpStage& s = p.stages[i];
    Stage& w = w_[i];
    const Index nx = s.nx(), nu = s.nu(), nc = s.nc();
    const Index nx1 = i + 1 < n ? p.stages[i + 1].nx() : 0;
    rows_ += nc;
    for (VectorXd* v : {&w.x, &w.dx, &w.rx, &w.gx, &w.p, &w.pi, &w.dpi}) v->resize(nx);
    for (VectorXd* v : {&w.u, &w.du, &w.ru, &w.gu, &w.k}) v->resize(nu);
    for (VectorXd* v : {&w.lam, &w.s, &w.dlam, &w.ds, &w.dsAff, &w.dlamAff, &w.rp, &w.rc, &w.sigma, &w.tmp}) v->resize(nc);
    for (VectorXd* v : {&w.re, &w.Pre}) v->resize(nx1);
    w.P.resize(nx, nx);
    w.Qt.resize(nx, nx);
    w.K.resize(nu, nx);
    w.Se.resize(nu, nx);
    w.St.resize(nu, nx);
    w.Rt.resize(nu, nu);
    w.PA.resize(nx1, nx);
    w.PB.resize(nx1, nu);
    w.W.resize(nc, std::max(nx, nu));
  }
}

// Residuals of the KKT conditions at the iterate (pi_0 = 0: x_0 is free).
void RiccatiIpm::residuals(const OcpQp& p) {
  const size_t n = p.stages.size();
  termScale_ = 0.0;  // the size of the stationarity's terms, to which its residual is compared
  for (size_t i = 0; i < n; ++i) {
    const OcpStage& s = p.stages[i];
    Stage& w = w_[i];
    w.rx.noalias() = s.Q * w.x;
    termScale_ = std::max(termScale_, infNorm(w.rx));
    w.rx += s.q;
    if (i > 0) w.rx -= w.pi;
    if (s.nc()) w.rx.noalias() += s.C.transpose() * w.lam;
    if (s.nu()) {
      w.rx.noalias() += s.S.transpose() * w.u;
      w.ru.noalias() = s.S * w.x;
      w.ru.noalias() += s.R * w.u;
      termScale_ = std::max(termScale_, infNorm(w.ru));
      w.ru += s.r;
      if (s.nc()) w.ru.noalias() += s.D.transpose() * w.lam;
    }
    if (s.nc()) {
      w.rp.noalias() = s.C * w.x;
      if (s.nu()) w.rp.noalias() += s.D * w.u;
      w.rp += w.s - s.d;
    }
    if (i + 1 < n) {
      const Stage& w1 = w_[i + 1];
      w.rx.noalias() += s.A.transpose() * w1.pi;
      if (s.nu()) w.ru.noalias() += s.B.transpose() * w1.pi;
      w.re.noalias() = s.A * w.x;
      if (s.nu()) w.re.noalias() += s.B * w.u;
      w.re += s.b - w1.x;
    }
  }
}

// The matrix part of the Riccati recursion for the Hessian with the barrier term
// [C D]' diag(lambda / s) [C D]; kept for the predictor's and the corrector's vector passes.
bool RiccatiIpm::factor(const OcpQp& p) {
  const int N = p.horizon();
  for (int i = N; i >= 0; --i) {
    const OcpStage& s = p.stages[static_cast<size_t>(i)];
    Stage& w = w_[static_cast<size_t>(i)];
    const Index nu = s.nu();
    w.sigma = w.lam.cwiseQuotient(w.s);
    w.Qt = s.Q;
    if (s.nc()) {
      w.W.leftCols(s.nx()) = w.sigma.asDiagonal() * s.C;
      w.Qt.noalias() += s.C.transpose() * w.W.leftCols(s.nx());
    }
    if (i == N) {
      w.P = w.Qt;
      continue;
    }
    const Stage& w1 = w_[static_cast<size_t>(i + 1)];
    w.PA.noalias() = w1.P * s.A;
    w.P = w.Qt;
    w.P.noalias() += s.A.transpose() * w.PA;  // Qe
    if (nu) {
      w.Rt = s.R;
      w.Se = s.S;
      if (s.nc()) {
        w.Se.noalias() += s.D.transpose() * w.W.leftCols(s.nx());
        w.W.leftCols(nu) = w.sigma.asDiagonal() * s.D;
        w.Rt.noalias() += s.D.transpose() * w.W.leftCols(nu);
      }
      w.PB.noalias() = w1.P * s.B;
      w.Rt.noalias() += s.B.transpose() * w.PB;
      w.Se.noalias() += s.B.transpose() * w.PA;
      if (!cholesky(w.llt, w.Rt)) {
        spdlog::trace("sparse-ipm: stage {}: R + B'PB + D'Sigma D is not positive definite", i);
        return false;
      }
      w.K = -w.Se;
      w.llt.solveInPlace(w.K);
      w.P.noalias() += w.Se.transpose() * w.K;  // Qe - Se' Re^-1 Se
    }
    w.P = 0.5 * (w.P + w.P.transpose());
  }
  P0_ = w_[0].P;
  if (!cholesky(llt0_, P0_)) {
    spdlog::trace("sparse-ipm: the cost-to-go of x_0 is not positive definite (x_0 unbounded?)");
    return false;
  }
  return true;
}

// The vector pass and the forward sweep for the right-hand side of w.rc (complementarity).
void RiccatiIpm::solveStep(const OcpQp& p) {
  const int N = p.horizon();
  for (int i = N; i >= 0; --i) {
    const OcpStage& s = p.stages[static_cast<size_t>(i)];
    Stage& w = w_[static_cast<size_t>(i)];
    // reduced gradient: r + [C D]' (Sigma r_p - r_c / s)
    w.gx = w.rx;
    w.gu = w.ru;
    if (s.nc()) {
      w.tmp = w.sigma.cwiseProduct(w.rp) - w.rc.cwiseQuotient(w.s);
      w.gx.noalias() += s.C.transpose() * w.tmp;
      if (s.nu()) w.gu.noalias() += s.D.transpose() * w.tmp;
    }
    if (i == N) {
      w.p = w.gx;
      continue;
    }
    const Stage& w1 = w_[static_cast<size_t>(i + 1)];
    w.Pre.noalias() = w1.P * w.re;
    w.Pre += w1.p;
    w.p = w.gx;
    w.p.noalias() += s.A.transpose() * w.Pre;
    if (s.nu()) {
      w.k = w.gu;
      w.k.noalias() += s.B.transpose() * w.Pre;
      w.k = -w.k;
      w.llt.solveInPlace(w.k);
      w.p.noalias() += w.Se.transpose() * w.k;
    }
  }
  // x_0 is free: its multiplier is zero, P_0 dx_0 + p_0 = 0
  w_[0].dx = -w_[0].p;
  llt0_.solveInPlace(w_[0].dx);
  for (int i = 0; i <= N; ++i) {
    const OcpStage& s = p.stages[static_cast<size_t>(i)];
    Stage& w = w_[static_cast<size_t>(i)];
    if (s.nu()) {
      w.du.noalias() = w.K * w.dx;
      w.du += w.k;
    }
    if (i < N) {
      Stage& w1 = w_[static_cast<size_t>(i + 1)];
      w1.dx.noalias() = s.A * w.dx;
      if (s.nu()) w1.dx.noalias() += s.B * w.du;
      w1.dx += w.re;
      w1.dpi.noalias() = w1.P * w1.dx;
      w1.dpi += w1.p;
    }
    if (s.nc()) {
      w.ds.noalias() = -s.C * w.dx;
      if (s.nu()) w.ds.noalias() -= s.D * w.du;
      w.ds -= w.rp;
      w.dlam = -(w.lam.cwiseProduct(w.ds) + w.rc).cwiseQuotient(w.s);
    }
  }
}

double RiccatiIpm::maxStep() const {
  double a = 1.0;
  for (const Stage& w : w_)
    for (Index j = 0; j < w.s.size(); ++j) {
      if (w.ds(j) < 0) a = std::min(a, -w.s(j) / w.ds(j));
      if (w.dlam(j) < 0) a = std::min(a, -w.lam(j) / w.dlam(j));
    }
  return a;
}

// Farkas: the rows are inconsistent when some pi, lambda >= 0 give E' pi + F' lambda = 0 and
// e' pi + d' lambda < 0 (E y = e the dynamics, F y <= d the rows). A diverging iterate's
// multipliers, normalised, approach such a pair.
bool RiccatiIpm::certifiesInfeasibility(const OcpQp& p) const {
  double lmax = 0.0;
  for (const Stage& w : w_) lmax = std::max(lmax, infNorm(w.lam));
  if (!(lmax > 1e6)) return false;
  double gap = 0.0, res = 0.0, scale = 0.0;
  const size_t n = p.stages.size();
  for (size_t i = 0; i < n; ++i) {
    const OcpStage& s = p.stages[i];
    const Stage& w = w_[i];
    VectorXd ex = VectorXd::Zero(s.nx()), eu = VectorXd::Zero(s.nu());
    if (s.nc()) {
      ex.noalias() += s.C.transpose() * w.lam;
      if (s.nu()) eu.noalias() += s.D.transpose() * w.lam;
      gap += s.d.dot(w.lam);
      scale = std::max(scale, s.C.cwiseAbs().maxCoeff());
    }
    if (i > 0) ex -= w.pi;
    if (i + 1 < n) {
      ex.noalias() += s.A.transpose() * w_[i + 1].pi;
      if (s.nu()) eu.noalias() += s.B.transpose() * w_[i + 1].pi;
      gap -= s.b.dot(w_[i + 1].pi);
    }
    res = std::max({res, infNorm(ex), infNorm(eu)});
  }
  return res / lmax <= 1e-6 * (1.0 + scale) && gap / lmax < -1e-6;
}

solver::OcpQpSolution RiccatiIpm::solve(const OcpQp& p, const solver::OcpWarmStart* warm) {
  solver::checkShapes(p);
  const auto t0 = std::chrono::steady_clock::now();
  allocate(p);
  const size_t n = p.stages.size();
  const int N = p.horizon();
  double scaleD = 1.0, scaleP = 1.0;
  for (size_t i = 0; i < n; ++i) {
    const OcpStage& s = p.stages[i];
    Stage& w = w_[i];
    scaleD = std::max({scaleD, 1.0 + infNorm(s.q), 1.0 + infNorm(s.r)});
    scaleP = std::max({scaleP, 1.0 + infNorm(s.d), 1.0 + infNorm(s.b)});
    const bool haveX = warm && warm->x.size() == n && warm->x[i].size() == s.nx();
    const bool haveU = warm && warm->u.size() >= n - 1 && i < warm->u.size() && warm->u[i].size() == s.nu();
    if (haveX) w.x = warm->x[i]; else w.x.setZero();
    if (haveU) w.u = warm->u[i]; else w.u.setZero();
    w.pi.setZero();
    w.s.setOnes();
    w.lam.setOnes();
  }
  // Mehrotra's starting point: a full affine-scaling step from (s, lambda) = 1, then slacks and
  // multipliers shifted positive and balanced (Mehrotra 1992, section 7; Nocedal & Wright 16.6)
  residuals(p);
  if (factor(p)) {
    for (Stage& w : w_) w.rc = w.s.cwiseProduct(w.lam);
    solveStep(p);
    double ds = 0.0, dl = 0.0;
    for (size_t i = 0; i < n; ++i) {
      Stage& w = w_[i];
      w.x += w.dx;
      if (w.u.size()) w.u += w.du;
      if (i > 0) w.pi += w.dpi;
      if (w.s.size()) {
        w.s += w.ds;
        w.lam += w.dlam;
        ds = std::max(ds, -1.5 * w.s.minCoeff());
        dl = std::max(dl, -1.5 * w.lam.minCoeff());
      }
    }
    double sl = 0.0, ss = 0.0, sum = 0.0;
    for (Stage& w : w_) {
      w.s.array() += ds;
      w.lam.array() += dl;
      sl += w.s.dot(w.lam);
      ss += w.s.sum();
      sum += w.lam.sum();
    }
    const double es = sum > 0 ? 0.5 * sl / sum : 0.0, el = ss > 0 ? 0.5 * sl / ss : 0.0;
    for (Stage& w : w_) {
      w.s.array() += es;
      w.lam.array() += el;
      w.s = w.s.cwiseMax(1e-10);
      w.lam = w.lam.cwiseMax(1e-10);
    }
  }
  solver::OcpQpSolution out;
  out.status = QpStatus::IterationLimit;
  int it = 0;
  for (;; ++it) {
    residuals(p);
    double rd = 0.0, rpr = 0.0, gap = 0.0;
    for (const Stage& w : w_) {
      rd = std::max({rd, infNorm(w.rx), infNorm(w.ru)});
      rpr = std::max({rpr, infNorm(w.re), infNorm(w.rp)});
      gap += w.s.dot(w.lam);
    }
    const double mu = rows_ ? gap / static_cast<double>(rows_) : 0.0;
    double f = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const OcpStage& s = p.stages[i];
      const Stage& w = w_[i];
      f += 0.5 * w.x.dot(s.Q * w.x) + s.q.dot(w.x);
      if (s.nu()) f += 0.5 * w.u.dot(s.R * w.u) + w.u.dot(s.S * w.x) + s.r.dot(w.u);
    }
    out.objective = f;
    spdlog::trace("sparse-ipm it {}: f {:.10g} |r_d| {:.3e} (scale {:.3e}) |r_p| {:.3e} (scale {:.3e}) gap {:.3e}", it, f, rd,
                  std::max(scaleD, 1.0 + termScale_), rpr, scaleP, gap);
    if (rd <= opt_.tolerance * std::max(scaleD, 1.0 + termScale_) && rpr <= opt_.tolerance * scaleP && gap <= opt_.gapTolerance * (1.0 + std::abs(f))) {
      out.status = QpStatus::Optimal;
      break;
    }
    if (it > 0 && certifiesInfeasibility(p)) {
      out.status = QpStatus::Infeasible;
      break;
    }
    if (it >= opt_.maxIterations) {
      out.status = QpStatus::IterationLimit;
      break;
    }
    if (opt_.timeLimit > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > opt_.timeLimit) {
      out.status = QpStatus::TimeLimit;
      break;
    }
    if (!factor(p)) {
      out.status = QpStatus::NumericalFailure;
      break;
    }
    // predictor (affine scaling): r_c = s o lambda
    for (Stage& w : w_) w.rc = w.s.cwiseProduct(w.lam);
    solveStep(p);
    double alpha = maxStep();
    double gapAff = 0.0;
    for (Stage& w : w_) {
      gapAff += (w.s + alpha * w.ds).dot(w.lam + alpha * w.dlam);
      w.dsAff = w.ds;
      w.dlamAff = w.dlam;
    }
    const double sigma = rows_ && gap > 0 ? std::pow(std::clamp(gapAff / gap, 0.0, 1.0), 3) : 0.0;
    // corrector (Mehrotra): r_c = s o lambda + ds_aff o dlam_aff - sigma mu
    if (rows_) {
      for (Stage& w : w_) w.rc = w.s.cwiseProduct(w.lam) + w.dsAff.cwiseProduct(w.dlamAff) - VectorXd::Constant(w.s.size(), sigma * mu);
      solveStep(p);
      alpha = std::min(1.0, 0.995 * maxStep());
    }
    for (size_t i = 0; i < n; ++i) {
      Stage& w = w_[i];
      w.x += alpha * w.dx;
      if (w.u.size()) w.u += alpha * w.du;
      if (i > 0) w.pi += alpha * w.dpi;
      if (w.s.size()) {
        w.s += alpha * w.ds;
        w.lam += alpha * w.dlam;
      }
    }
  }
  out.iterations = it;
  out.x.resize(n);
  out.u.resize(n);
  out.pi.resize(n);
  out.lambda.resize(n);
  for (size_t i = 0; i < n; ++i) {
    out.x[i] = w_[i].x;
    out.u[i] = w_[i].u;
    out.pi[i] = i > 0 ? w_[i].pi : VectorXd::Zero(w_[i].x.size());
    out.lambda[i] = w_[i].lam;
  }
  (void)N;
  return out;
}

}  // namespace pcmpc::plugins
