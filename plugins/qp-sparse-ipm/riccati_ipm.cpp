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
      // small outputs from long inner dimensions: coefficient-wise products (no GEMM packing)
      w.W.leftCols(s.nx()) = w.sigma.asDiagonal() * s.C;
      w.Qt += s.C.transpose().lazyProduct(w.W.leftCols(s.nx()));
    }
    if (i == N) {
      w.P = w.Qt;
      continue;
    }
    const Stage& w1 = w_[static_cast<size_t>(i + 1)];
    w.PA = w1.P.lazyProduct(s.A);
    w.P = w.Qt;
    w.P += s.A.transpose().lazyProduct(w.PA);  // Qe
    if (nu) {
      w.Rt = s.R;
      w.Se = s.S;
      if (s.nc()) {
        w.Se += s.D.transpose().lazyProduct(w.W.leftCols(s.nx()));
        w.W.leftCols(nu) = w.sigma.asDiagonal() * s.D;
        w.Rt += s.D.transpose().lazyProduct(w.W.leftCols(nu));
      }
      w.PB = w1.P.lazyProduct(s.B);
      w.Rt += s.B.transpose().lazyProduct(w.PB);
      w.Se += s.B.transpose().lazyProduct(w.PA);
      if (!cholesky(w.llt, w.Rt)) {
        spdlog::trace("sparse-ipm: stage {}: R + B'PB + D'Sigma D is not positive definite", i);
        return false;
      }
      w.K = -w.Se;
      w.llt.solveInPlace(w.K);
      w.P += w.Se.transpose().lazyProduct(w.K);  // Qe - Se' Re^-1 Se
    }
    w.P = 0.5 * (w.P + w.P.transpose());
  }
  P0_ = w_[0].P;
  if (P0_.rows() == 0) return true;  // no initial state (a dense QP whose equalities fix every variable)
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
  if (w_[0].dx.size()) llt0_.solveInPlace(w_[0].dx);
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
  constexpr double kBig = std::numeric_limits<double>::infinity();
  double a = 1.0;
  for (const Stage& w : w_) {
    if (!w.s.size()) continue;
    a = std::min(a, (w.ds.array() < 0).select(-w.s.array() / w.ds.array(), kBig).minCoeff());
    a = std::min(a, (w.dlam.array() < 0).select(-w.lam.array() / w.dlam.array(), kBig).minCoeff());
  }
  return a;
}

// Farkas: the rows are inconsistent when some pi, lambda >= 0 give E' pi + F' lambda = 0 and
// e' pi + d' lambda < 0 (E y = e the dynamics, F y <= d the rows). A diverging iterate's
// multipliers, normalised, approach such a pair.
bool RiccatiIpm::certifiesInfeasibility(const OcpQp& p, double costScale) const {
  double lmax = 0.0;
  for (const Stage& w : w_) lmax = std::max(lmax, infNorm(w.lam));
  if (!(lmax > 1e6 * costScale)) return false;  // multipliers far beyond what the cost can explain
  double gap = 0.0, res = 0.0, res1 = 0.0, scale = 0.0, ynorm = 0.0;
  const size_t n = p.stages.size();
  for (size_t i = 0; i < n; ++i) {
    const OcpStage& s = p.stages[i];
    const Stage& w = w_[i];
    VectorXd ex = VectorXd::Zero(s.nx()), eu = VectorXd::Zero(s.nu());
    if (s.nc()) {
      ex.noalias() += s.C.transpose() * w.lam;
      if (s.nu()) eu.noalias() += s.D.transpose() * w.lam;
      gap += s.d.dot(w.lam);
      if (s.C.size()) scale = std::max(scale, s.C.cwiseAbs().maxCoeff());
      if (s.D.size()) scale = std::max(scale, s.D.cwiseAbs().maxCoeff());
    }
    if (i > 0) ex -= w.pi;
    if (i + 1 < n) {
      ex.noalias() += s.A.transpose() * w_[i + 1].pi;
      if (s.nu()) eu.noalias() += s.B.transpose() * w_[i + 1].pi;
      gap -= s.b.dot(w_[i + 1].pi);
    }
    res = std::max({res, infNorm(ex), infNorm(eu)});
    res1 += ex.lpNorm<1>() + (eu.size() ? eu.lpNorm<1>() : 0.0);
    ynorm = std::max({ynorm, infNorm(w.x), infNorm(w.u)});
  }
  // For a feasible problem, with y* any feasible point, d'lam + e'pi >= y*'(E'pi + F'lam)
  // >= -|y*|_inf |E'pi + F'lam|_1: the gap must beat that bound (the iterate's size standing in
  // for |y*|), not only be negative.
  const double rho = res / lmax, g = gap / lmax;
  return rho <= 1e-6 * (1.0 + scale) && g < -1e-6 && g < -(1.0 + ynorm) * res1 / lmax;
}

solver::OcpQpSolution RiccatiIpm::interiorPoint(const OcpQp& p, const solver::OcpWarmStart* warm,
                                                std::chrono::steady_clock::time_point t0) {
  allocate(p);
  const size_t n = p.stages.size();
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
    // infeasible: the rows stay violated while the multipliers diverge along a Farkas certificate
    if (it > 0 && rpr > opt_.tolerance * scaleP && certifiesInfeasibility(p, std::max(scaleD, 1.0 + termScale_))) {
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
      // the barrier term's spread broke the factorisation: accept an iterate that is already
      // within 100 times the tolerances (the limit of the recursion's accuracy), else fail
      const bool close = rd <= 100 * opt_.tolerance * std::max(scaleD, 1.0 + termScale_) &&
                         rpr <= 100 * opt_.tolerance * scaleP && gap <= 100 * opt_.gapTolerance * (1.0 + std::abs(f));
      out.status = close ? QpStatus::Optimal : QpStatus::NumericalFailure;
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
      // Safeguard: once only complementarity is left, a step must shrink the gap. Mehrotra's
      // second-order term can make the iterates cycle (gap up, down, up: case study 1's TMPC, whose
      // loose state rows have slacks of 1e4); then take a centring step instead, shortened until
      // the gap falls.
      auto gapAt = [&](double a) {
        double g = 0.0;
        for (const Stage& w : w_) g += (w.s + a * w.ds).dot(w.lam + a * w.dlam);
        return g;
      };
      const bool feasible = rd <= opt_.tolerance * std::max(scaleD, 1.0 + termScale_) && rpr <= opt_.tolerance * scaleP;
      if (feasible && gapAt(alpha) > (1.0 - 0.01 * alpha) * gap) {
        const double centre = std::max(sigma, 0.3);
        for (Stage& w : w_) w.rc = w.s.cwiseProduct(w.lam) - VectorXd::Constant(w.s.size(), centre * mu);
        solveStep(p);
        alpha = std::min(1.0, 0.995 * maxStep());
        for (int h = 0; h < 30 && gapAt(alpha) > (1.0 - 0.01 * alpha) * gap; ++h) alpha *= 0.5;
      }
    }
    spdlog::trace("sparse-ipm it {}: sigma {:.3e} alpha {:.3e}", it, sigma, alpha);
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
  return out;
}

// Constraint screening (a working set of rows, exact in the end): the IPM's cost is linear in the
// number of rows, and a level's corridor repeats a many-faceted tube at every stage of which only a
// few facets can be active. Rows are chosen by their distance at the warm start; after each solve
// every dropped row is checked, the violated ones join, and the problem is solved again. The
// returned point is then optimal for the whole problem: it satisfies every row and the KKT
// conditions with zero multipliers on the rows left out.
solver::OcpQpSolution RiccatiIpm::solve(const OcpQp& p, const solver::OcpWarmStart* warm) {
  solver::checkShapes(p);
  const auto t0 = std::chrono::steady_clock::now();
  const size_t n = p.stages.size();
  Index rows = 0, dims = 0;
  for (const auto& s : p.stages) {
    rows += s.nc();
    dims += s.nx() + s.nu();
  }
  const bool haveWarm = warm && warm->x.size() == n;
  if (!opt_.screening || !haveWarm || rows <= 4 * dims) return interiorPoint(p, warm, t0);
  // rows by their scaled distance at the warm start: the violated ones and the nearest few
  std::vector<std::vector<Index>> keep(n);
  std::vector<VectorXd> dist(n);
  auto distances = [&](const std::vector<VectorXd>& x, const std::vector<VectorXd>& u) {
    for (size_t i = 0; i < n; ++i) {
      const OcpStage& s = p.stages[i];
      if (!s.nc()) continue;
      dist[i] = s.d - s.C * x[i];
      if (s.nu()) dist[i].noalias() -= s.D * u[i];
      for (Index r = 0; r < s.nc(); ++r) {
        double norm = s.C.row(r).lpNorm<Eigen::Infinity>();
        if (s.nu()) norm = std::max(norm, s.D.row(r).lpNorm<Eigen::Infinity>());
        dist[i](r) /= std::max(norm, 1e-300);
      }
    }
  };
  for (size_t i = 0; i < n; ++i)
    if (warm->x[i].size() != p.stages[i].nx() || (p.stages[i].nu() && (i >= warm->u.size() || warm->u[i].size() != p.stages[i].nu())))
      return interiorPoint(p, warm, t0);
  distances(warm->x, warm->u);
  for (size_t i = 0; i < n; ++i) {
    const Index nc = p.stages[i].nc();
    if (!nc) continue;
    std::vector<Index> order(static_cast<size_t>(nc));
    for (Index r = 0; r < nc; ++r) order[static_cast<size_t>(r)] = r;
    const Index k = std::min<Index>(nc, p.stages[i].nx() + p.stages[i].nu() + 1);
    std::partial_sort(order.begin(), order.begin() + k, order.end(),
                      [&](Index a, Index b) { return dist[i](a) < dist[i](b); });
    keep[i].assign(order.begin(), order.begin() + k);
    for (Index r = k; r < nc; ++r)
      if (dist[i](order[static_cast<size_t>(r)]) <= 0) keep[i].push_back(order[static_cast<size_t>(r)]);
  }
  // the previous solve's final working set, when the problem has the same row structure (the next
  // MPC step: neighbouring stages bind similar facets)
  std::vector<Index> shape(n);
  for (size_t i = 0; i < n; ++i) shape[i] = p.stages[i].nc();
  if (shape == lastShape_)
    for (size_t i = 0; i < n; ++i) {
      std::vector<char> in(static_cast<size_t>(shape[i]), 0);
      for (Index r : keep[i]) in[static_cast<size_t>(r)] = 1;
      for (Index r : lastKeep_[i])
        if (!in[static_cast<size_t>(r)]) keep[i].push_back(r);
    }
  OcpQp sub = p;
  solver::OcpWarmStart ws = *warm;
  int total = 0;
  for (int round = 0; round < opt_.screeningRounds; ++round) {
    for (size_t i = 0; i < n; ++i) {
      const OcpStage& s = p.stages[i];
      OcpStage& t = sub.stages[i];
      const Index k = static_cast<Index>(keep[i].size());
      t.C.resize(k, s.nx());
      t.D.resize(k, s.nu());
      t.d.resize(k);
      for (Index j = 0; j < k; ++j) {
        const Index r = keep[i][static_cast<size_t>(j)];
        t.C.row(j) = s.C.row(r);
        if (s.nu()) t.D.row(j) = s.D.row(r);
        t.d(j) = s.d(r);
      }
    }
    solver::OcpQpSolution r = interiorPoint(sub, &ws, t0);
    Index kept = 0;
    for (const auto& k : keep) kept += static_cast<Index>(k.size());
    spdlog::debug("sparse-ipm: working-set round {}: {} of {} rows, {} iterations: {}", round + 1, kept, rows, r.iterations,
                  solver::toString(r.status));
    total += r.iterations;
    r.iterations = total;
    if (r.status == QpStatus::Infeasible || r.status == QpStatus::TimeLimit) {
      // an infeasible subset: the whole problem is infeasible (multipliers on the subset's rows)
      for (size_t i = 0; i < n; ++i) {
        VectorXd lam = VectorXd::Zero(p.stages[i].nc());
        for (size_t j = 0; j < keep[i].size(); ++j) lam(keep[i][j]) = r.lambda[i](static_cast<Index>(j));
        r.lambda[i] = lam;
      }
      return r;
    }
    if (!r.ok()) break;  // not converged on the subset: every row below
    distances(r.x, r.u);
    bool added = false;
    for (size_t i = 0; i < n; ++i) {
      const OcpStage& s = p.stages[i];
      if (!s.nc()) continue;
      std::vector<char> in(static_cast<size_t>(s.nc()), 0);
      for (Index k : keep[i]) in[static_cast<size_t>(k)] = 1;
      const double tol = opt_.tolerance * (1.0 + infNorm(s.d));
      // the most violated few of this stage join (all violated ones would crowd in the neighbours
      // of the one that binds)
      std::vector<Index> viol;
      for (Index k = 0; k < s.nc(); ++k)
        if (!in[static_cast<size_t>(k)] && dist[i](k) < tol) viol.push_back(k);
      const size_t cap = static_cast<size_t>(std::max<Index>(1, s.nx() + s.nu()));
      if (viol.size() > cap)
        std::partial_sort(viol.begin(), viol.begin() + static_cast<std::ptrdiff_t>(cap), viol.end(),
                          [&](Index a, Index b) { return dist[i](a) < dist[i](b); });
      for (size_t j = 0; j < std::min(cap, viol.size()); ++j) {
        keep[i].push_back(viol[j]);
        added = true;
      }
    }
    if (!added) {  // every row holds: the multipliers of the dropped rows are zero
      lastShape_ = shape;
      lastKeep_ = keep;
      for (size_t i = 0; i < n; ++i) {
        VectorXd lam = VectorXd::Zero(p.stages[i].nc());
        for (size_t j = 0; j < keep[i].size(); ++j) lam(keep[i][j]) = r.lambda[i](static_cast<Index>(j));
        r.lambda[i] = lam;
      }
      return r;
    }
    ws.x = r.x;
    ws.u = r.u;
  }
  solver::OcpQpSolution r = interiorPoint(p, &ws, t0);  // the working set did not settle: all rows
  r.iterations += total;
  return r;
}

}  // namespace pcmpc::plugins
