#pragma once
// Feasible regions of linear MPC problems: N-step controllable sets (low dimension, by projection)
// and ray shooting (any dimension, one LP).
#include <Eigen/Core>
#include <optional>

#include "sets/polytope.hpp"

namespace pcmpc::sets {

/// The constraint structure of a condensed linear (tube) MPC problem:
///   z_{i+1} = A z_i + B v_i, z_i in stateSet (i = 1..N), v_i in inputSet, z_N in terminalSet,
///   inputs held over blocks of `blocking` steps (anchored at time 0),
///   and x in {z_0} (+) initialTube when a tube is given (else z_0 = x).
struct LinearMpcSpec {
  Eigen::MatrixXd A, B;
  int horizon = 1;
  int blocking = 1;
  Polytope stateSet;
  Polytope inputSet;
  std::optional<Polytope> terminalSet;
  std::optional<Polytope> initialTube;
  /// z_0 in stateSet too (a level whose tube absorbed a sampled model-error bound constrains its
  /// initial nominal state: hierarchy::LevelSpec::initialStateInX); otherwise z_1 .. z_N only.
  bool initialStateInX = false;
};

struct RayResult {
  bool feasible = false;  ///< x0 itself is feasible (t = 0); false also when no t in [0, tMax] is
  double t = 0.0;         ///< largest t in [0, tMax] with x0 + t d feasible (capped at tMax); 0 when none is
  double tMin = 0.0;      ///< smallest such t (0 when x0 is feasible: the feasible t form the interval [tMin, t])
  bool capped = false;    ///< t reached tMax
  bool any = false;       ///< some t in [0, tMax] is feasible
};

/// Largest t in [0, tMax] such that the MPC problem is feasible from x0 + t d, and whether x0 itself
/// is (the feasible region is convex: the feasible t are an interval; one LP for each end, the
/// second only for d != 0).
RayResult rayShoot(const LinearMpcSpec& spec, const Eigen::VectorXd& x0, const Eigen::VectorXd& d,
                   double tMax = 1e9);

/// Set of initial states x from which the problem is feasible (needs a terminal set;
/// state dimension <= 3; bounded sets). Projection by vertex enumeration of the lifted set.
Polytope controllableSet(const LinearMpcSpec& spec);

/// One backward step of length L with a constant input: {x : exists u in U, A^j x + S_j u in X
/// (j = 1..L), A^L x + S_L u in target}.
Polytope backwardReach(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Polytope& X, const Polytope& U,
                       const Polytope& target, int L);

}  // namespace pcmpc::sets
