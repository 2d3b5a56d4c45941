#include "sets/invariant.hpp"

#include <sstream>

#include "control/lqr.hpp"
#include "sets/lp.hpp"
#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::sets {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

Polytope feedbackAdmissible(const Polytope& X, const Polytope& U, const MatrixXd& K) {
  requireShape(K, U.dim(), X.dim(), "feedback gain K");
  return X.intersect(U.preimage(K));
}

InvariantResult maxPositiveInvariant(const MatrixXd& AK, const Polytope& C, const InvariantOptions& opt) {
  const Index n = AK.rows();
  requireShape(AK, n, n, "invariant set: A_K");
  if (C.dim() != n) throw ShapeError("invariant set: constraint set has dimension " + std::to_string(C.dim()) + ", A_K is " + shapeString(n, n));
  const Polytope C0 = C.removeRedundant();
  if (C0.isEmpty()) throw Error("invariant set: the constraint set is empty");
  MatrixXd H = C0.H();
  VectorXd h = C0.h();
  MatrixXd At = MatrixXd::Identity(n, n);
  for (int k = 1; k <= opt.maxIterations; ++k) {
    At = AK * At;
    const MatrixXd cand = C0.H() * At;  // rows of C pulled back k steps: C_H A_K^k x <= C_h
    LinearProgram lp(H, h);
    std::vector<Index> added;
    for (Index i = 0; i < cand.rows(); ++i) {
      const LpResult r = lp.maximize(cand.row(i).transpose());
      const bool redundant = r.status == LpStatus::Optimal && r.value <= C0.h()(i) + opt.tolerance * (1.0 + std::abs(C0.h()(i)));
      if (!redundant) added.push_back(i);
    }
    if (added.empty()) {
      InvariantResult out{Polytope(H, h).removeRedundant(), k - 1};
      return out;
    }
    const Index m = H.rows();
    H.conservativeResize(m + static_cast<Index>(added.size()), n);
    h.conservativeResize(m + static_cast<Index>(added.size()));
    for (size_t j = 0; j < added.size(); ++j) {
      H.row(m + static_cast<Index>(j)) = cand.row(added[j]);
      h(m + static_cast<Index>(j)) = C0.h()(added[j]);
    }
  }
  std::ostringstream os;
  os << "invariant set: not finitely determined within " << opt.maxIterations
     << " iterations (spectral radius of A_K " << control::spectralRadius(AK)
     << "); the constraint set must be bounded with the origin in its interior";
  throw NumericalError(os.str());
}

}  // namespace pcmpc::sets
