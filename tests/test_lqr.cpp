// Unit: framework/control/lqr -- DARE, LQR, Lyapunov, Schur check.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "control/lqr.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using namespace pcmpc::control;

namespace {
MatrixXd doubleIntegratorA() { return (MatrixXd(2, 2) << 1, 1, 0, 1).finished(); }
MatrixXd doubleIntegratorB() { return (MatrixXd(2, 1) << 0, 1).finished(); }

// Independent reference: plain Riccati value iteration, many steps.
MatrixXd riccatiIteration(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R, int iters) {
  MatrixXd P = Q;
  for (int i = 0; i < iters; ++i) {
    const MatrixXd S = R + B.transpose() * P * B;
    P = Q + A.transpose() * P * A - A.transpose() * P * B * S.inverse() * B.transpose() * P * A;
  }
  return P;
}
}  // namespace

TEST(Lqr, CaseStudy1GainMatchesPaperInOurSignConvention) {
  const auto r = dlqr(doubleIntegratorA(), doubleIntegratorB(), MatrixXd::Identity(2, 2), MatrixXd::Constant(1, 1, 10));
  // paper: K = [0.2054, 0.7835] in MATLAB's u = -Kx convention
  EXPECT_NEAR(r.K(0, 0), -0.2054, 1e-4);
  EXPECT_NEAR(r.K(0, 1), -0.7835, 1e-4);
  EXPECT_TRUE(isSchurStable(doubleIntegratorA() + doubleIntegratorB() * r.K));
}

TEST(Lqr, CaseStudy1TerminalCostMatchesDesignReference) {
  const auto r = dlqr(doubleIntegratorA(), doubleIntegratorB(), MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_NEAR(r.P(0, 0), 2.947, 1e-3);
  EXPECT_NEAR(r.P(0, 1), 2.369, 1e-3);
  EXPECT_NEAR(r.P(1, 0), 2.369, 1e-3);
  EXPECT_NEAR(r.P(1, 1), 4.613, 1e-3);
}

TEST(Lqr, CaseStudy2ParentGainAndTerminalCost) {
  const MatrixXd A = (MatrixXd(2, 2) << 0, 1, 0.46, 0).finished();
  const auto r20 = dlqr(A, doubleIntegratorB(), MatrixXd::Identity(2, 2), MatrixXd::Constant(1, 1, 20));
  EXPECT_NEAR(r20.K(0, 0), -0.0505, 1e-4);
  EXPECT_NEAR(r20.K(0, 1), 0.0, 1e-8);
  const auto r1 = dlqr(A, doubleIntegratorB(), MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_NEAR(r1.P(0, 0), 1.1443, 1e-4);
  EXPECT_NEAR(r1.P(1, 1), 2.1443, 1e-4);
  EXPECT_NEAR(r1.P(0, 1), 0.0, 1e-8);
}

TEST(Lqr, DareAgreesWithRiccatiValueIterationOnRandomSystems) {
  std::mt19937 rng(7);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 4, m = 1 + trial % 2;
    MatrixXd A = MatrixXd::NullaryExpr(n, n, [&] { return nd(rng); });
    A /= std::max(1.0, 0.9 * spectralRadius(A));  // spectral radius <= ~1.1: iteration converges
    const MatrixXd B = MatrixXd::NullaryExpr(n, m, [&] { return nd(rng); });
    const MatrixXd Q = MatrixXd::Identity(n, n), R = MatrixXd::Identity(m, m);
    const MatrixXd P = solveDare(A, B, Q, R);
    const MatrixXd Pref = riccatiIteration(A, B, Q, R, 5000);
    EXPECT_LT((P - Pref).norm() / Pref.norm(), 1e-9) << "trial " << trial;
  }
}

TEST(Lqr, SlowModeGainWithLargeInputPenalty) {
  // R = 10^4 gives eigenvalues near the unit circle; value iteration is slow, doubling is not.
  const auto r = dlqr(doubleIntegratorA(), doubleIntegratorB(), MatrixXd::Identity(2, 2), MatrixXd::Constant(1, 1, 1e4));
  const MatrixXd Pref = riccatiIteration(doubleIntegratorA(), doubleIntegratorB(), MatrixXd::Identity(2, 2),
                                         MatrixXd::Constant(1, 1, 1e4), 200000);
  EXPECT_LT((r.P - Pref).norm() / Pref.norm(), 1e-8);
  EXPECT_TRUE(isSchurStable(doubleIntegratorA() + doubleIntegratorB() * r.K));
}

TEST(Lyapunov, ResidualBelow1e10OnRandomStableMatrices) {
  std::mt19937 rng(3);
  std::normal_distribution<double> nd;
  for (int n : {1, 2, 3, 5, 8, 14}) {
    MatrixXd A = MatrixXd::NullaryExpr(n, n, [&] { return nd(rng); });
    A *= 0.95 / spectralRadius(A);
    const MatrixXd M = MatrixXd::NullaryExpr(n, n, [&] { return nd(rng); });
    const MatrixXd Q = M * M.transpose() + MatrixXd::Identity(n, n);
    const MatrixXd P = solveDiscreteLyapunov(A, Q);
    const double res = (A.transpose() * P * A - P + Q).norm() / P.norm();
    EXPECT_LT(res, 1e-10) << "n = " << n;
  }
}

TEST(Lyapunov, TerminalCostOfLqrGainEqualsDareSolution) {
  const MatrixXd A = doubleIntegratorA(), B = doubleIntegratorB();
  const auto r = dlqr(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  const MatrixXd P = terminalCost(A, B, r.K, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_LT((P - r.P).norm(), 1e-9);
}

TEST(Lyapunov, RejectsUnstableMatrixWithSpectralRadiusInMessage) {
  try {
    solveDiscreteLyapunov(doubleIntegratorA(), MatrixXd::Identity(2, 2));
    FAIL() << "expected an error";
  } catch (const pcmpc::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("spectral radius 1"), std::string::npos) << e.what();
  }
}

TEST(Schur, DetectsStabilityAndShapes) {
  EXPECT_FALSE(isSchurStable(doubleIntegratorA()));
  const MatrixXd K = (MatrixXd(1, 2) << -0.2054, -0.7835).finished();
  EXPECT_TRUE(isSchurStable(doubleIntegratorA() + doubleIntegratorB() * K));
  const MatrixXd Kwrong = (MatrixXd(1, 2) << 0.2054, 0.7835).finished();  // MATLAB sign: unstable here
  EXPECT_FALSE(isSchurStable(doubleIntegratorA() + doubleIntegratorB() * Kwrong));
  EXPECT_THROW(spectralRadius(MatrixXd::Zero(2, 3)), pcmpc::ShapeError);
  EXPECT_THROW(dlqr(doubleIntegratorA(), doubleIntegratorB(), MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1)),
               pcmpc::ShapeError);
}
