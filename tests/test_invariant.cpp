// Unit: framework/sets/invariant -- maximal positively invariant sets.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "control/lqr.hpp"
#include "sets/invariant.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc::sets;

namespace {
struct Case {
  MatrixXd AK;
  Polytope C;
};
Case doubleIntegratorCase() {
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  const auto lqr = pcmpc::control::dlqr(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  const Polytope X = Polytope::symmetricBox((VectorXd(2) << 40.77, 9996.41).finished());
  const Polytope U = Polytope::symmetricBox(VectorXd::Constant(1, 2.86));
  return {A + B * lqr.K, feedbackAdmissible(X, U, lqr.K)};
}
}  // namespace

TEST(Invariant, TerminalSetIsInvariantAndAdmissible) {
  const Case c = doubleIntegratorCase();
  const auto r = maxPositiveInvariant(c.AK, c.C);
  EXPECT_GT(r.determinedness, 0);
  // A_K O subset O: the preimage form, one LP per facet
  EXPECT_TRUE(r.set.preimage(c.AK).contains(r.set, 1e-7));
  EXPECT_TRUE(c.C.contains(r.set, 1e-7));
  EXPECT_FALSE(r.set.isEmpty());
}

TEST(Invariant, NoSampledPointOutsideIsInvariantAdmissible) {
  const Case c = doubleIntegratorCase();
  const auto r = maxPositiveInvariant(c.AK, c.C);
  const auto bb = c.C.boundingBox();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u1(-45, 45), u2(-20, 20);
  int outside = 0, inside = 0;
  for (int k = 0; k < 4000; ++k) {
    VectorXd x(2);
    x << u1(rng), u2(rng);
    // brute force: simulate 400 steps and check the constraints at every one
    VectorXd y = x;
    bool admissible = true;
    for (int t = 0; t < 400 && admissible; ++t) {
      admissible = c.C.contains(y, 1e-9);
      y = c.AK * y;
    }
    const double v = r.set.violation(x);
    if (std::abs(v) < 1e-6) continue;  // too close to the boundary to judge
    EXPECT_EQ(admissible, v < 0) << "x = " << x.transpose();
    (v < 0 ? inside : outside)++;
  }
  EXPECT_GT(inside, 50);
  EXPECT_GT(outside, 50);
  (void)bb;
}

TEST(Invariant, IterationCapGivesClearError) {
  const MatrixXd AK = (MatrixXd(2, 2) << 0.999, 0.05, -0.05, 0.999).finished();
  const Polytope C = Polytope::box((VectorXd(2) << -1, -1).finished(), (VectorXd(2) << 1, 100).finished());
  try {
    maxPositiveInvariant(AK, C, {3, 1e-9});
    FAIL();
  } catch (const pcmpc::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("not finitely determined within 3"), std::string::npos) << e.what();
  }
}
