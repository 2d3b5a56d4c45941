#pragma once
// Maximal positively invariant set of x+ = A_K x inside a constraint set C (Gilbert & Tan 1991).
#include <Eigen/Core>

#include "sets/polytope.hpp"

namespace pcmpc::sets {

struct InvariantOptions {
  int maxIterations = 500;
  double tolerance = 1e-9;
};

struct InvariantResult {
  Polytope set;          ///< O_inf, redundancy-free
  int determinedness = 0;  ///< k* with O_inf = O_{k*} (finite determination index)
};

/// O_inf = {x : A_K^t x in C for all t >= 0}. C should be bounded with the origin in its interior.
/// Throws NumericalError when not finitely determined within maxIterations.
InvariantResult maxPositiveInvariant(const Eigen::MatrixXd& AK, const Polytope& C, const InvariantOptions& opt = {});

/// Admissible set of a linear feedback u = K x: {x in X : K x in U}.
Polytope feedbackAdmissible(const Polytope& X, const Polytope& U, const Eigen::MatrixXd& K);

}  // namespace pcmpc::sets
