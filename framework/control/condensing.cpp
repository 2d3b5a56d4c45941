#include "control/condensing.hpp"

#include <algorithm>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::control {

using Eigen::Index;
using Eigen::MatrixXd;

void blockPattern(int N, int r, long k0, std::vector<int>& out) {
  if (N < 1) throw Error("blockPattern: horizon must be at least 1");
  if (r < 1) throw Error("blockPattern: blocking must be at least 1");
  out.resize(static_cast<size_t>(N));
  const long first = k0 / r;
  for (int j = 0; j < N; ++j) out[static_cast<size_t>(j)] = static_cast<int>((k0 + j) / r - first);
}

std::vector<int> blockPattern(int N, int r, long k0) {
  std::vector<int> out;
  blockPattern(N, r, k0, out);
  return out;
}

Prediction condense(const MatrixXd& A, const MatrixXd& B, const std::vector<int>& blockOf) {
  const Index n = A.rows(), m = B.cols();
  requireShape(A, n, n, "condense: A");
  requireShape(B, n, m, "condense: B");
  const int N = static_cast<int>(blockOf.size());
  Prediction p;
  p.numBlocks = N ? *std::max_element(blockOf.begin(), blockOf.end()) + 1 : 0;
  p.Phi.resize(n * (N + 1), n);
  p.Gamma = MatrixXd::Zero(n * (N + 1), m * p.numBlocks);
  p.Phi.topRows(n).setIdentity();
  for (int i = 0; i < N; ++i) {
    // x_{i+1} = A x_i + B u_{blk(i)}
    p.Phi.middleRows(n * (i + 1), n) = A * p.Phi.middleRows(n * i, n);
    p.Gamma.middleRows(n * (i + 1), n) = A * p.Gamma.middleRows(n * i, n);
    p.Gamma.block(n * (i + 1), m * blockOf[static_cast<size_t>(i)], n, m) += B;
  }
  return p;
}

}  // namespace pcmpc::control
