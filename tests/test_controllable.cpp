// Unit: framework/sets/controllable -- N-step controllable sets and ray shooting.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>

#include "sets/controllable.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc::sets;

namespace {
LinearMpcSpec smallSpec(int N, int r) {
  LinearMpcSpec s;
  s.A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  s.B = (MatrixXd(2, 1) << 0.5, 1).finished();
  s.horizon = N;
  s.blocking = r;
  s.stateSet = Polytope::symmetricBox((VectorXd(2) << 20, 3).finished());
  s.inputSet = Polytope::symmetricBox(VectorXd::Constant(1, 1.0));
  s.terminalSet = Polytope::symmetricBox((VectorXd(2) << 1, 0.5).finished());
  return s;
}

// Where the ray x0 + t d leaves a polytope given in halfspace form (independent of any LP).
double exitDistance(const Polytope& K, const VectorXd& x0, const VectorXd& d) {
  double t = std::numeric_limits<double>::infinity();
  for (int i = 0; i < K.numConstraints(); ++i) {
    const double rate = K.H().row(i).dot(d);
    if (rate > 1e-14) t = std::min(t, (K.h()(i) - K.H().row(i).dot(x0)) / rate);
  }
  return t;
}
}  // namespace

TEST(Controllable, RayShootingHitsTheProjectedBoundary) {
  const LinearMpcSpec s = smallSpec(6, 1);
  const Polytope K = controllableSet(s);
  std::mt19937 rng(2);
  std::normal_distribution<double> nd;
  for (int k = 0; k < 25; ++k) {
    const VectorXd d = VectorXd::NullaryExpr(2, [&] { return nd(rng); }).normalized();
    const RayResult r = rayShoot(s, VectorXd::Zero(2), d);
    ASSERT_TRUE(r.feasible);
    // two independent methods (one LP in condensed form vs backward projection) agree
    EXPECT_NEAR(r.t, exitDistance(K, VectorXd::Zero(2), d), 1e-6) << "direction " << d.transpose();
  }
}

TEST(Controllable, MembershipMatchesFeasibilityLpAtSamples) {
  const LinearMpcSpec s = smallSpec(5, 1);
  const Polytope K = controllableSet(s);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u1(-20, 20), u2(-3, 3);
  int in = 0;
  for (int k = 0; k < 300; ++k) {
    const VectorXd x = (VectorXd(2) << u1(rng), u2(rng)).finished();
    const RayResult r = rayShoot(s, x, VectorXd::Zero(2), 1.0);
    if (std::abs(K.violation(x)) < 1e-6) continue;
    EXPECT_EQ(r.feasible, K.contains(x)) << x.transpose();
    in += r.feasible;
  }
  EXPECT_GT(in, 10);
}

TEST(Controllable, BlockingShrinksTheSetAndLongerHorizonsGrowIt) {
  const Polytope K1 = controllableSet(smallSpec(8, 1));
  const Polytope K2 = controllableSet(smallSpec(8, 2));
  const Polytope K4 = controllableSet(smallSpec(4, 1));
  EXPECT_TRUE(K1.contains(K2, 1e-7));
  EXPECT_TRUE(K1.contains(K4, 1e-7));
  EXPECT_FALSE(K4.contains(K1, 1e-7));
  // partial first block: N = 7 with r = 2 is blocks of length 2,2,2,1 from time 0
  const RayResult r = rayShoot(smallSpec(7, 2), VectorXd::Zero(2), VectorXd::Unit(2, 0));
  EXPECT_TRUE(r.feasible);
  const Polytope K7 = controllableSet(smallSpec(7, 2));
  EXPECT_NEAR(exitDistance(K7, VectorXd::Zero(2), VectorXd::Unit(2, 0)), r.t, 1e-6);
}

TEST(Controllable, InitialTubeEnlargesTheSetByTheTube) {
  LinearMpcSpec s = smallSpec(5, 1);
  const Polytope K0 = controllableSet(s);
  s.initialTube = Polytope::symmetricBox(VectorXd::Constant(2, 0.25));
  const Polytope KE = controllableSet(s);
  const RayResult r = rayShoot(s, VectorXd::Zero(2), VectorXd::Unit(2, 0));
  EXPECT_NEAR(exitDistance(KE, VectorXd::Zero(2), VectorXd::Unit(2, 0)), r.t, 1e-6);
  // sigma_{K (+) E} = sigma_K + sigma_E in every direction
  for (double a : {0.0, 0.7, 1.9, 3.0, 4.4}) {
    const VectorXd d = (VectorXd(2) << std::cos(a), std::sin(a)).finished();
    EXPECT_NEAR(KE.support(d), K0.support(d) + 0.25 * d.lpNorm<1>(), 1e-6);
  }
}

TEST(Controllable, InfeasibleStartAndDimensionLimit) {
  const LinearMpcSpec s = smallSpec(3, 1);
  EXPECT_FALSE(rayShoot(s, (VectorXd(2) << 19, 3).finished(), VectorXd::Unit(2, 0)).feasible);
  LinearMpcSpec big;
  big.A = MatrixXd::Identity(4, 4) * 0.5;
  big.B = MatrixXd::Identity(4, 1);
  big.stateSet = Polytope::symmetricBox(VectorXd::Ones(4));
  big.inputSet = Polytope::symmetricBox(VectorXd::Ones(1));
  big.terminalSet = big.stateSet;
  EXPECT_THROW(controllableSet(big), pcmpc::Error);
  EXPECT_TRUE(rayShoot(big, VectorXd::Zero(4), VectorXd::Unit(4, 0)).feasible);
}
