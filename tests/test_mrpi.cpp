// Unit: framework/sets/mrpi -- epsilon-outer approximation of the minimal RPI set.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

#include "sets/mrpi.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc::sets;

namespace {
const MatrixXd A1 = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
const MatrixXd B1 = (MatrixXd(2, 1) << 0, 1).finished();
const MatrixXd K1 = (MatrixXd(1, 2) << -0.2054, -0.7835).finished();
}  // namespace

TEST(Mrpi, CaseStudy1SupportsMatchDesignReference) {
  const MrpiOuter E(A1 + B1 * K1, Polytope::symmetricBox(VectorXd::Ones(2)), {1e-6, 5000});
  EXPECT_NEAR(E.support(VectorXd::Unit(2, 0)), 9.1172, 1e-3);
  EXPECT_NEAR(E.support(-VectorXd::Unit(2, 0)), 9.1172, 1e-3);
  EXPECT_NEAR(E.support(VectorXd::Unit(2, 1)), 3.5371, 1e-3);
  EXPECT_NEAR(E.support(K1.row(0).transpose()), 2.0932, 1e-3);
  EXPECT_GT(E.terms(), 5);
  EXPECT_LT(E.alpha(), 1e-6);
}

TEST(Mrpi, CaseStudy1TightenedBoundsWithinTwoPercentOfPaper) {
  const MrpiOuter E(A1 + B1 * K1, Polytope::symmetricBox(VectorXd::Ones(2)), {1e-2, 5000});
  const Polytope X = Polytope::box((VectorXd(2) << -50, -10000).finished(), (VectorXd(2) << 10000, 10000).finished());
  const Polytope Xt = X.pontryagin(E);  // rows: x1 <= , -x1 <= , x2 <= , -x2 <=
  EXPECT_NEAR(-Xt.h()(1), -40.77, 0.02 * 40.77);
  EXPECT_NEAR(Xt.h()(0), 9990.77, 0.02 * 9990.77);
  EXPECT_NEAR(Xt.h()(2), 9996.41, 0.02 * 9996.41);
  EXPECT_NEAR(5.0 - E.support(K1.row(0).transpose()), 2.86, 0.02 * 2.86);
}

TEST(Mrpi, CaseStudy2ParentTubeMatchesPaper) {
  const MatrixXd A = (MatrixXd(2, 2) << 0, 1, 0.46, 0).finished();
  const MatrixXd K = (MatrixXd(1, 2) << -0.051, 0).finished();
  const Polytope W = Polytope::box((VectorXd(2) << 0, -0.4).finished(), (VectorXd(2) << 0, 0.4).finished());
  const MrpiOuter E(A + B1 * K, W, {1e-6, 5000});
  EXPECT_GT(E.inflation(), 0.0);  // W has an empty interior
  EXPECT_NEAR(E.support(VectorXd::Unit(2, 0)), 0.6768, 1e-3);
  EXPECT_NEAR(E.support(VectorXd::Unit(2, 1)), 0.6768, 1e-3);
  EXPECT_NEAR(E.support(K.row(0).transpose()), 0.0345, 1e-3);
  EXPECT_NEAR(E.support(VectorXd::Unit(2, 0)), 0.68, 0.02 * 0.68);
  // the Parent's nominal input bound built from this support is checked on the example's sets.json
  // (test_examples_e2e: CaseStudy2NonlinearChildThroughTheCli)
}

TEST(Mrpi, Rakovic2005ExampleAlphaAtTen) {
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 1, 1).finished();
  const MatrixXd K = (MatrixXd(1, 2) << -1.17, -1.03).finished();
  const double a10 = mrpiAlpha(A + B * K, Polytope::symmetricBox(VectorXd::Ones(2)), 10);
  EXPECT_NEAR(a10, 1.9e-5, 0.1e-5);
}

TEST(Mrpi, DisturbedTrajectoriesNeverLeaveTheTube) {
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 1, 1).finished();
  const MatrixXd K = (MatrixXd(1, 2) << -1.17, -1.03).finished();
  const MatrixXd AK = A + B * K;
  const MrpiOuter E(AK, Polytope::symmetricBox(VectorXd::Ones(2)), {1e-3, 5000});
  const Polytope F = E.polytope();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ud(-1, 1);
  std::bernoulli_distribution coin(0.5);
  const MatrixXd V = F.vertices();
  for (int run = 0; run < 4; ++run) {
    VectorXd e = V.col(run % V.cols());  // start on the boundary of the tube
    for (int k = 0; k < 10000; ++k) {
      VectorXd w(2);
      if (run % 2)  // alternate uniform and worst-case (vertex) disturbances
        w << ud(rng), ud(rng);
      else
        w << (coin(rng) ? 1 : -1), (coin(rng) ? 1 : -1);
      e = AK * e + w;
      ASSERT_TRUE(F.contains(e, 1e-9)) << "left the tube at step " << k << " of run " << run;
    }
  }
  // the explicit polytope and the support-function form agree
  for (int i = 0; i < F.numConstraints(); ++i)
    EXPECT_NEAR(E.support(F.H().row(i).transpose()), F.h()(i), 1e-7);
}

TEST(Mrpi, RejectsUnstableAndNearlyUnstableClosedLoops) {
  const Polytope W = Polytope::symmetricBox(VectorXd::Ones(2));
  try {
    MrpiOuter(A1, W);
    FAIL();
  } catch (const pcmpc::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("not Schur stable"), std::string::npos) << e.what();
  }
  const MatrixXd slow = 0.9999 * MatrixXd::Identity(2, 2);
  try {
    MrpiOuter(slow, W, {1e-6, 200});
    FAIL();
  } catch (const pcmpc::NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("too close to the unit circle"), std::string::npos) << e.what();
  }
}

// Rakovic et al. 2005: the epsilon-outer approximation F = F_s / (1 - alpha) satisfies
// F_inf subset F subset F_inf (+) epsilon B_inf, so for every direction d
//   sigma_Finf(d) <= sigma_F(d) <= sigma_Finf(d) + epsilon |d|_1,
// with sigma_Finf(d) = sum_{i >= 0} sigma_W((A_K^i)' d) summed here by brute force (W the unit box:
// sigma_W(c) = |c|_1; A_K's spectral radius is 0.65, so 400 terms leave < 1e-70).
TEST(Mrpi, EpsilonOuterApproximationLiesBetweenTheMinimalRpiSetAndItsEpsilonEnlargement) {
  const MatrixXd AK = A1 + B1 * K1;
  auto sigmaInf = [&](const VectorXd& d) {
    double s = 0.0;
    VectorXd c = d;  // (A_K^i)' d
    for (int i = 0; i < 400; ++i) {
      s += c.lpNorm<1>();
      c = AK.transpose() * c;
    }
    return s;
  };
  const std::vector<VectorXd> dirs = {VectorXd::Unit(2, 0), -VectorXd::Unit(2, 0), VectorXd::Unit(2, 1), -VectorXd::Unit(2, 1),
                                      K1.row(0).transpose(), (VectorXd(2) << 1, -2).finished(), (VectorXd(2) << 3, 1).finished()};
  for (double eps : {0.3, 0.1, 1e-2, 1e-3}) {
    const MrpiOuter E(AK, Polytope::symmetricBox(VectorXd::Ones(2)), {eps, 5000});
    for (const VectorXd& d : dirs) {
      const double exact = sigmaInf(d), approx = E.support(d);
      EXPECT_GE(approx, exact - 1e-9) << "epsilon " << eps << ", d = " << d.transpose() << ": not an outer approximation";
      EXPECT_LE(approx, exact + eps * d.lpNorm<1>() + 1e-9)
          << "epsilon " << eps << ", d = " << d.transpose() << ": " << approx - exact << " above the minimal RPI set";
    }
  }
}
