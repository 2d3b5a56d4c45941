#include "sets/controllable.hpp"

#include <map>

#include "control/condensing.hpp"
#include "sets/lp.hpp"
#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::sets {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
void checkSpec(const LinearMpcSpec& s) {
  const Index n = s.A.rows(), m = s.B.cols();
  requireShape(s.A, n, n, "MPC spec: A");
  requireShape(s.B, n, m, "MPC spec: B");
  if (s.stateSet.dim() != n) throw ShapeError("MPC spec: state set has dimension " + std::to_string(s.stateSet.dim()) + ", expected " + std::to_string(n));
  if (s.inputSet.dim() != m) throw ShapeError("MPC spec: input set has dimension " + std::to_string(s.inputSet.dim()) + ", expected " + std::to_string(m));
  if (s.terminalSet && s.terminalSet->dim() != n) throw ShapeError("MPC spec: terminal set has the wrong dimension");
  if (s.initialTube && s.initialTube->dim() != n) throw ShapeError("MPC spec: initial tube has the wrong dimension");
  if (s.horizon < 1 || s.blocking < 1) throw Error("MPC spec: horizon and blocking must be at least 1");
}
}  // namespace

RayResult rayShoot(const LinearMpcSpec& spec, const VectorXd& x0, const VectorXd& d, double tMax) {
  checkSpec(spec);
  const Index n = spec.A.rows(), m = spec.B.cols();
  requireSize(x0, n, "rayShoot: start point");
  requireSize(d, n, "rayShoot: direction");
  const auto blocks = control::blockPattern(spec.horizon, spec.blocking, 0);
  const control::Prediction P = control::condense(spec.A, spec.B, blocks);
  const Index nu = m * P.numBlocks;
  const Index ne = spec.initialTube ? n : 0;
  const Index nv = 1 + nu + ne;  // [t, U, e]
  const int N = spec.horizon;
  const Polytope& X = spec.stateSet;
  const int firstX = spec.initialStateInX ? 0 : 1;
  const Index rows = (N + 1 - firstX) * X.numConstraints() + P.numBlocks * spec.inputSet.numConstraints() +
                     (spec.terminalSet ? spec.terminalSet->numConstraints() : 0) +
                     (spec.initialTube ? spec.initialTube->numConstraints() : 0);
  MatrixXd Aineq = MatrixXd::Zero(rows, nv);
  VectorXd b(rows);
  Index r = 0;
  // z_i = Phi_i (x0 + t d - e) + Gamma_i U
  auto addStateRows = [&](const Polytope& S, int i) {
    const MatrixXd Phi = P.Phi.middleRows(n * i, n), Gam = P.Gamma.middleRows(n * i, n);
    const Index k = S.numConstraints();
    Aineq.block(r, 0, k, 1) = S.H() * Phi * d;
    Aineq.block(r, 1, k, nu) = S.H() * Gam;
    if (ne) Aineq.block(r, 1 + nu, k, ne) = -S.H() * Phi;
    b.segment(r, k) = S.h() - S.H() * Phi * x0;
    r += k;
  };
  for (int i = firstX; i <= N; ++i) addStateRows(X, i);
  for (int j = 0; j < P.numBlocks; ++j) {
    const Index k = spec.inputSet.numConstraints();
    Aineq.block(r, 1 + m * j, k, m) = spec.inputSet.H();
    b.segment(r, k) = spec.inputSet.h();
    r += k;
  }
  if (spec.terminalSet) addStateRows(*spec.terminalSet, N);
  if (spec.initialTube) {
    const Index k = spec.initialTube->numConstraints();
    Aineq.block(r, 1 + nu, k, ne) = spec.initialTube->H();
    b.segment(r, k) = spec.initialTube->h();
    r += k;
  }
  VectorXd lo = VectorXd::Constant(nv, -std::numeric_limits<double>::infinity());
  VectorXd hi = VectorXd::Constant(nv, std::numeric_limits<double>::infinity());
  lo(0) = 0.0;
  hi(0) = tMax;
  LinearProgram lp(Aineq, b, lo, hi);
  const LpResult res = lp.maximize(VectorXd::Unit(nv, 0));
  RayResult out;
  if (res.status == LpStatus::Infeasible) return out;
  if (res.status != LpStatus::Optimal) throw NumericalError(std::string("rayShoot: LP ") + toString(res.status));
  out.any = true;
  out.t = res.value;
  out.capped = res.value >= tMax * (1 - 1e-12);
  if (d.lpNorm<Eigen::Infinity>() > 0) {
    // the near end: a region that does not hold x0 is met only further along d (t > 0)
    const LpResult near = lp.maximize(-VectorXd::Unit(nv, 0));
    if (near.status != LpStatus::Optimal) throw NumericalError(std::string("rayShoot: LP (near end) ") + toString(near.status));
    out.tMin = std::max(0.0, -near.value);
  }
  out.feasible = out.tMin <= 1e-9 * (1.0 + out.t);
  return out;
}

Polytope backwardReach(const MatrixXd& A, const MatrixXd& B, const Polytope& X, const Polytope& U,
                       const Polytope& target, int L) {
  const Index n = A.rows(), m = B.cols();
  MatrixXd Aj = MatrixXd::Identity(n, n);
  MatrixXd Sj = MatrixXd::Zero(n, m);
  std::vector<std::pair<MatrixXd, VectorXd>> parts;
  for (int j = 1; j <= L; ++j) {
    Sj = A * Sj + B;  // S_j = sum_{l<j} A^l B
    Aj = A * Aj;
    MatrixXd Hl(X.numConstraints(), n + m);
    Hl << X.H() * Aj, X.H() * Sj;
    parts.emplace_back(Hl, X.h());
  }
  MatrixXd Ht(target.numConstraints(), n + m);
  Ht << target.H() * Aj, target.H() * Sj;
  parts.emplace_back(Ht, target.h());
  MatrixXd Hu = MatrixXd::Zero(U.numConstraints(), n + m);
  Hu.rightCols(m) = U.H();
  parts.emplace_back(Hu, U.h());
  Index rows = 0;
  for (auto& p : parts) rows += p.first.rows();
  MatrixXd H(rows, n + m);
  VectorXd h(rows);
  Index r = 0;
  for (auto& p : parts) {
    H.middleRows(r, p.first.rows()) = p.first;
    h.segment(r, p.first.rows()) = p.second;
    r += p.first.rows();
  }
  const Polytope lifted = Polytope(H, h).removeRedundant();
  if (lifted.isEmpty()) return Polytope(lifted.H().leftCols(n), lifted.h());  // empty stays empty
  const MatrixXd V = lifted.vertices();
  return Polytope::hull(V.topRows(n)).removeRedundant();
}

Polytope controllableSet(const LinearMpcSpec& spec) {
  checkSpec(spec);
  const Index n = spec.A.rows();
  if (n > 3) throw Error("controllableSet: projection is implemented for state dimension <= 3 (got " + std::to_string(n) + "); use rayShoot");
  if (!spec.terminalSet) throw Error("controllableSet: the problem needs a terminal set");
  const auto blocks = control::blockPattern(spec.horizon, spec.blocking, 0);
  std::map<int, int> length;
  for (int b : blocks) ++length[b];
  // The terminal state must also satisfy the state constraint (z_N in X and in Z_f).
  Polytope K = spec.terminalSet->intersect(spec.stateSet).removeRedundant();
  for (auto it = length.rbegin(); it != length.rend(); ++it) {
    K = backwardReach(spec.A, spec.B, spec.stateSet, spec.inputSet, K, it->second);
    if (K.isEmpty()) return K;
  }
  if (spec.initialStateInX) K = K.intersect(spec.stateSet).removeRedundant();
  if (spec.initialTube) K = K.minkowskiSum(*spec.initialTube).removeRedundant();
  return K;
}

}  // namespace pcmpc::sets
