#include "control/lqr.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::control {

using Eigen::MatrixXd;

double spectralRadius(const MatrixXd& A) {
  if (A.rows() != A.cols()) throw ShapeError("spectralRadius: matrix must be square, got " + shapeString(A.rows(), A.cols()));
  if (A.size() == 0) return 0.0;
  return Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
}

bool isSchurStable(const MatrixXd& A, double margin) { return spectralRadius(A) < 1.0 - margin; }

namespace {
void checkLqrShapes(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R) {
  const auto n = A.rows();
  requireShape(A, n, n, "A");
  requireShape(B, n, B.cols(), "B");
  requireShape(Q, n, n, "Q");
  requireShape(R, B.cols(), B.cols(), "R");
}

double relResidualDare(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                       const MatrixXd& P) {
  const MatrixXd S = R + B.transpose() * P * B;
  const MatrixXd res = Q + A.transpose() * P * A -
                       A.transpose() * P * B * S.ldlt().solve(B.transpose() * P * A) - P;
  return res.norm() / std::max(1.0, P.norm());
}
}  // namespace

MatrixXd solveDare(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R) {
  checkLqrShapes(A, B, Q, R);
  const auto n = A.rows();
  Eigen::LLT<MatrixXd> Rllt(R);
  if (Rllt.info() != Eigen::Success) throw NumericalError("solveDare: R must be symmetric positive definite");
  // Structured doubling algorithm (Chu, Fan, Lin 2005): A_k, G_k, H_k -> H_k converges to P.
  MatrixXd Ak = A;
  MatrixXd Gk = B * Rllt.solve(B.transpose());
  MatrixXd Hk = Q;
  const MatrixXd I = MatrixXd::Identity(n, n);
  for (int it = 0; it < 100; ++it) {
    const Eigen::PartialPivLU<MatrixXd> W(I + Gk * Hk);
    const MatrixXd WinvA = W.solve(Ak);
    const MatrixXd WinvG = W.solve(Gk);
    const MatrixXd Hnext = Hk + Ak.transpose() * Hk * WinvA;
    const MatrixXd Gnext = Gk + Ak * WinvG * Ak.transpose();
    Ak = Ak * WinvA;
    const double change = (Hnext - Hk).norm() / std::max(1.0, Hnext.norm());
    Hk = 0.5 * (Hnext + Hnext.transpose());
    Gk = 0.5 * (Gnext + Gnext.transpose());
    if (change < 1e-15 || Ak.norm() < 1e-300) break;
  }
  // Newton-Kleinman refinement step polishes the doubling result to machine precision.
  for (int it = 0; it < 3; ++it) {
    const MatrixXd S = R + B.transpose() * Hk * B;
    const MatrixXd K = -S.ldlt().solve(B.transpose() * Hk * A);
    Hk = terminalCost(A, B, K, Q, R);
  }
  const double res = relResidualDare(A, B, Q, R, Hk);
  if (!std::isfinite(res) || res > 1e-8) {
    std::ostringstream os;
    os << "solveDare: no stabilising solution found (relative residual " << res
       << "); check that (A, B) is stabilisable and (A, Q) detectable";
    throw NumericalError(os.str());
  }
  return Hk;
}

LqrResult dlqr(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R) {
  const MatrixXd P = solveDare(A, B, Q, R);
  const MatrixXd S = R + B.transpose() * P * B;
  LqrResult out;
  out.K = -S.ldlt().solve(B.transpose() * P * A);
  out.P = P;
  return out;
}

MatrixXd solveDiscreteLyapunov(const MatrixXd& A, const MatrixXd& Q) {
  const auto n = A.rows();
  requireShape(A, n, n, "solveDiscreteLyapunov: A");
  requireShape(Q, n, n, "solveDiscreteLyapunov: Q");
  const double rho = spectralRadius(A);
  if (!(rho < 1.0)) {
    std::ostringstream os;
    os << "solveDiscreteLyapunov: A is not Schur stable (spectral radius " << rho << ")";
    throw NumericalError(os.str());
  }
  MatrixXd P;
  if (n <= 12) {
    // vec(A'PA) = (A' kron A') vec(P): solve (I - A' kron A') vec(P) = vec(Q).
    const MatrixXd At = A.transpose();
    MatrixXd M = MatrixXd::Identity(n * n, n * n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j) M.block(i * n, j * n, n, n) -= At(i, j) * At;
    const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n);
    const Eigen::VectorXd p = M.fullPivLu().solve(q);
    P = Eigen::Map<const MatrixXd>(p.data(), n, n);
  } else {
    // Smith doubling: P = sum_k (A')^k Q A^k.
    MatrixXd Ak = A;
    P = Q;
    for (int it = 0; it < 200; ++it) {
      const MatrixXd inc = Ak.transpose() * P * Ak;
      P += inc;
      Ak = Ak * Ak;
      if (inc.norm() <= 1e-16 * P.norm()) break;
    }
  }
  return 0.5 * (P + P.transpose());
}

MatrixXd terminalCost(const MatrixXd& A, const MatrixXd& B, const MatrixXd& K, const MatrixXd& Q,
                      const MatrixXd& R) {
  checkLqrShapes(A, B, Q, R);
  requireShape(K, B.cols(), A.rows(), "terminal gain K");
  const MatrixXd AK = A + B * K;
  // paper eq. (Lapunov): (A+BK)' P (A+BK) + Q + K'RK = P
  return solveDiscreteLyapunov(AK, Q + K.transpose() * R * K);
}

}  // namespace pcmpc::control
