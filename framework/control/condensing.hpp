#pragma once
// Condensed prediction of x_{i+1} = A x_i + B u_i with input blocking:
// stacked states [x_0; ...; x_N] = Phi x_0 + Gamma [u_blk0; u_blk1; ...].
#include <Eigen/Core>
#include <vector>

namespace pcmpc::control {

/// Block index of each of the N steps, blocks of length r anchored to absolute time k0:
/// step j belongs to block floor((k0 + j) / r) - floor(k0 / r), so the first block may be partial.
std::vector<int> blockPattern(int N, int r, long k0 = 0);
/// The same into `out` (its capacity reused).
void blockPattern(int N, int r, long k0, std::vector<int>& out);

struct Prediction {
  Eigen::MatrixXd Phi;    ///< n(N+1) x n
  Eigen::MatrixXd Gamma;  ///< n(N+1) x m * numBlocks
  int numBlocks = 0;
};

Prediction condense(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const std::vector<int>& blockOf);

}  // namespace pcmpc::control
