#pragma once
// Stage-structured ("optimal control") convex QPs, the uncondensed form of a level's problem:
//   min  sum_{i=0}^{N} 1/2 [x_i; u_i]' [Q_i S_i'; S_i R_i] [x_i; u_i] + q_i' x_i + r_i' u_i
//   s.t. x_{i+1} = A_i x_i + B_i u_i + b_i        (i = 0..N-1)
//        C_i x_i + D_i u_i <= d_i                  (i = 0..N)
// The initial state x_0 is a decision variable (its set constraint is stage 0's rows). Dimensions
// may change from stage to stage: nx_i = Q_i.rows(), nu_i = R_i.rows() (0 allowed, nu_N = 0), so
// input blocking is a hold state plus input-free stages.
#include <Eigen/Core>
#include <vector>

#include "solver/qp.hpp"

namespace pcmpc::solver {

struct OcpStage {
  Eigen::MatrixXd Q, S, R;  ///< nx x nx, nu x nx, nu x nu
  Eigen::VectorXd q, r;     ///< nx, nu
  Eigen::MatrixXd A, B;     ///< nx_{i+1} x nx, nx_{i+1} x nu (empty at the last stage)
  Eigen::VectorXd b;        ///< nx_{i+1}
  Eigen::MatrixXd C, D;     ///< nc x nx, nc x nu
  Eigen::VectorXd d;        ///< nc
  Eigen::Index nx() const { return Q.rows(); }
  Eigen::Index nu() const { return R.rows(); }
  Eigen::Index nc() const { return d.size(); }
};

struct OcpQp {
  std::vector<OcpStage> stages;  ///< N + 1 stages
  int horizon() const { return static_cast<int>(stages.size()) - 1; }
};

struct OcpQpSolution {
  QpStatus status = QpStatus::NumericalFailure;
  std::vector<Eigen::VectorXd> x, u;  ///< per stage
  std::vector<Eigen::VectorXd> pi;    ///< pi[i] multiplies x_i = A x_{i-1} + ... (pi[0] = 0)
  std::vector<Eigen::VectorXd> lambda;  ///< >= 0, per stage rows
  double objective = 0.0;
  int iterations = 0;
  bool ok() const { return status == QpStatus::Optimal; }
};

/// Primal warm start (a previous plan, shifted); it need not be feasible. sparse-ipm's Mehrotra
/// start makes its first full step land on the same point whatever the primal guess, so there it
/// only chooses the working set of rows when `screening` is on.
struct OcpWarmStart {
  std::vector<Eigen::VectorXd> x, u;
};

/// The stage-structured side of a QP solver plugin (QpSolver::staged()).
class StagedQpSolver {
 public:
  virtual ~StagedQpSolver() = default;
  virtual OcpQpSolution solve(const OcpQp& p, const OcpWarmStart* warm = nullptr) = 0;
};

/// Throws ShapeError naming the stage and the matrix when shapes disagree.
void checkShapes(const OcpQp& p);
/// The same QP with variables [x_0; u_0; x_1; u_1; ...; x_N] and the dynamics as equalities
/// (rows x_{i+1} - A x_i - B u_i = b_i), for dense solvers and for checks.
QpProblem toDense(const OcpQp& p);
/// A stage solution stacked in toDense's variable order.
Eigen::VectorXd stack(const OcpQp& p, const OcpQpSolution& s);
double objective(const OcpQp& p, const std::vector<Eigen::VectorXd>& x, const std::vector<Eigen::VectorXd>& u);

}  // namespace pcmpc::solver
