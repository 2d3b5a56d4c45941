#pragma once
// Linear-quadratic design tools in pcmpc's sign convention: u = v + K (x - z), A + B K Schur.
#include <Eigen/Core>

namespace pcmpc::control {

/// Spectral radius of a square matrix.
double spectralRadius(const Eigen::MatrixXd& A);

/// True when every eigenvalue of A lies strictly inside the unit circle by `margin`.
bool isSchurStable(const Eigen::MatrixXd& A, double margin = 0.0);

/// Stabilising solution P of the discrete algebraic Riccati equation
/// P = Q + A'PA - A'PB (R + B'PB)^{-1} B'PA  (structured doubling, then a residual check).
Eigen::MatrixXd solveDare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                          const Eigen::MatrixXd& R);

struct LqrResult {
  Eigen::MatrixXd K;  ///< gain in our convention: u = K x, A + B K Schur stable
  Eigen::MatrixXd P;  ///< DARE solution (cost-to-go x'Px)
};

/// Discrete LQR gain. MATLAB's dlqr returns -K.
LqrResult dlqr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
               const Eigen::MatrixXd& R);

/// Solution P of the discrete Lyapunov equation A' P A - P + Q = 0 (A Schur stable).
Eigen::MatrixXd solveDiscreteLyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);

/// Terminal cost of paper eq. (Lapunov): (A+BK)' P (A+BK) + Q + K' R K = P.
Eigen::MatrixXd terminalCost(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& K,
                             const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R);

}  // namespace pcmpc::control
