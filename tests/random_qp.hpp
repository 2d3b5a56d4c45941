#pragma once
// Test helper: a random strictly convex QP with a known feasible point (tests of the QP solvers).
#include <Eigen/Dense>
#include <random>

#include "solver/qp.hpp"

namespace pcmpc::testing {

/// n variables, m inequalities, meq equalities; the unconstrained minimum lies far outside, so many
/// rows are active. `infeasible` makes rows 0 and 1 contradict each other.
inline solver::QpProblem randomQp(std::mt19937& rng, int n, int m, int meq = 0, bool infeasible = false) {
  using Eigen::MatrixXd;
  using Eigen::VectorXd;
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(0, 1);
  solver::QpProblem p;
  const MatrixXd M = MatrixXd::NullaryExpr(n, n, [&] { return nd(rng); });
  p.H = M * M.transpose() / n + 0.1 * MatrixXd::Identity(n, n);
  p.g = 5 * VectorXd::NullaryExpr(n, [&] { return nd(rng); });
  const VectorXd xf = VectorXd::NullaryExpr(n, [&] { return nd(rng); });
  p.Aeq = MatrixXd::NullaryExpr(meq, n, [&] { return nd(rng); });
  p.beq = p.Aeq * xf;
  p.Ain = MatrixXd::NullaryExpr(m, n, [&] { return nd(rng); });
  p.bin = p.Ain * xf + VectorXd::NullaryExpr(m, [&] { return ud(rng) < 0.3 ? 0.0 : ud(rng); });
  if (infeasible && m >= 2) {
    p.Ain.row(1) = -p.Ain.row(0);
    p.bin(1) = -p.bin(0) - 1.0;  // a'x <= b and a'x >= b + 1
  }
  return p;
}

}  // namespace pcmpc::testing
