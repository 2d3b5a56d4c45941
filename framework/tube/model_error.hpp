#pragma once
// Bounds on what a level's linear tube analysis leaves out when its model is nonlinear, by
// sampling the model over boxes of states and inputs (corners and uniform points). They turn a
// linear tube design into one for the nonlinear error dynamics (docs/composing-hierarchies.md,
// "Tubes for nonlinear models"):
//
// Child, ancillary law u = v + K e: e+ = f(z + e, v + K e) - f(z, v) + w
//   = A_K e + r + w,  r = int_0^1 (J(z + s e, v + s K e) - [A B]) [e; K e] ds   (mean value form),
//   so |r| <= M [|e|; |K e|] elementwise with M >= |J(x, u) - [A B]| over x in X (+) E, u in U.
// Parent predicting z+ = A z + B v for a nonlinear system: the level below's nominal follows f,
//   e+ = A_K e + d,  d = f(x, u) - A x - B u over the states and inputs the level below can take.
#include <Eigen/Core>
#include <cstdint>

#include "model/model.hpp"

namespace pcmpc::tube {

struct SamplingOptions {
  int samples = 4000;          ///< uniform points besides the corners (all 2^(n+m) up to n + m = 12, else 4096 random ones)
  std::uint64_t seed = 1;      ///< the sample sequence (deterministic)
};

/// Elementwise max over the samples of |[Fx Fu](x, u) - [A B]|, n x (n + m).
Eigen::MatrixXd jacobianDeviationBound(const model::Model& f, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                       const Eigen::VectorXd& xLo, const Eigen::VectorXd& xHi, const Eigen::VectorXd& uLo,
                                       const Eigen::VectorXd& uHi, const SamplingOptions& o = {});

/// Elementwise max over the samples of |f(x, u) - g(x, u)|: the model the level below follows
/// against a Parent's linear prediction (d above), or two discretisations of one system (a
/// level's prediction model against the plant's).
Eigen::VectorXd modelDifferenceBound(const model::Model& f, const model::Model& g, const Eigen::VectorXd& xLo,
                                     const Eigen::VectorXd& xHi, const Eigen::VectorXd& uLo, const Eigen::VectorXd& uHi,
                                     const SamplingOptions& o = {});

}  // namespace pcmpc::tube
