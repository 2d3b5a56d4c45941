// Unit: framework/sets/template_rpi -- RPI sets with fixed facet directions, and
// framework/tube/certificate (the LP certificate every tube gets).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "control/lqr.hpp"
#include "sets/mrpi.hpp"
#include "sets/template_rpi.hpp"
#include "tube/certificate.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc::sets;

namespace {
// The triple integrator of the any-dimension issue, with an LQR gain.
struct Triple {
  MatrixXd A = (MatrixXd(3, 3) << 1, 1, 0.5, 0, 1, 1, 0, 0, 1).finished();
  MatrixXd B = (MatrixXd(3, 1) << 1.0 / 6, 0.5, 1).finished();
  MatrixXd K = pcmpc::control::dlqr(A, B, MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1)).K;
  MatrixXd AK = A + B * K;
  Polytope W = Polytope::symmetricBox(VectorXd::Constant(3, 0.05));
};

// Brute force: simulate e+ = A_K e + w from points of E under random vertex disturbances; every
// successor stays in E.
void expectInvariantBySimulation(const Polytope& E, const MatrixXd& AK, const VectorXd& wHalf, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> coin(0, 1);
  const auto bb = E.boundingBox();
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  int tested = 0;
  for (int s = 0; s < 4000 && tested < 300; ++s) {
    VectorXd e(E.dim());
    for (Eigen::Index i = 0; i < e.size(); ++i) e(i) = bb.first(i) + ud(rng) * (bb.second(i) - bb.first(i));
    if (!E.contains(e, 0.0)) continue;
    ++tested;
    for (int step = 0; step < 20; ++step) {
      VectorXd w(e.size());
      for (Eigen::Index i = 0; i < e.size(); ++i) w(i) = coin(rng) ? wHalf(i) : -wHalf(i);
      e = AK * e + w;
      ASSERT_LE(E.distance(e), 1e-9) << "left E at step " << step;
    }
  }
  EXPECT_GT(tested, 50);
}
}  // namespace

TEST(TemplateRpi, TripleIntegratorDefaultTemplateIsCertifiedAndSmallerThanTheStateBox) {
  const Triple t;
  const MatrixXd C = defaultTemplate(t.AK);
  const auto r = templateRpi(t.AK, t.W, C);
  EXPECT_EQ(r.set.numConstraints(), C.rows());
  const auto cert = pcmpc::tube::certify(r.set, t.AK, t.W);
  EXPECT_TRUE(cert.robustlyInvariant) << cert.worstExcess;
  EXPECT_TRUE(r.set.isBounded());
  expectInvariantBySimulation(r.set, t.AK, VectorXd::Constant(3, 0.05), 3);
  // it contains the minimal RPI set: the mRPI outer approximation's supports bound it from below
  const MrpiOuter F(t.AK, t.W, {1e-6, 5000});
  for (Eigen::Index i = 0; i < C.rows(); ++i) EXPECT_GE(r.set.h()(i), F.support(C.row(i).transpose()) - 1e-5);
}

TEST(TemplateRpi, SixStatesWithTwoInputs) {
  // two decoupled triple integrators driven by two inputs, coupled by a small term
  MatrixXd A = MatrixXd::Zero(6, 6), B = MatrixXd::Zero(6, 2);
  const Triple t;
  A.topLeftCorner(3, 3) = t.A;
  A.bottomRightCorner(3, 3) = t.A;
  A(0, 3) = 0.05;
  B.block(0, 0, 3, 1) = t.B;
  B.block(3, 1, 3, 1) = t.B;
  const MatrixXd K = pcmpc::control::dlqr(A, B, MatrixXd::Identity(6, 6), MatrixXd::Identity(2, 2)).K;
  const Polytope W = Polytope::symmetricBox(VectorXd::Constant(6, 0.02));
  const auto r = templateRpi(A + B * K, W, defaultTemplate(A + B * K));
  EXPECT_TRUE(pcmpc::tube::certify(r.set, A + B * K, W).robustlyInvariant);
  expectInvariantBySimulation(r.set, A + B * K, VectorXd::Constant(6, 0.02), 5);
}

TEST(TemplateRpi, AxisBoxAloneCannotBoundTheDoubleIntegrator) {
  // |A_K| elementwise has spectral radius > 1 for cs1's gain, so no axis box is invariant
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  const MatrixXd K = (MatrixXd(1, 2) << -0.2054, -0.7835).finished();
  const MatrixXd box = (MatrixXd(4, 2) << 1, 0, -1, 0, 0, 1, 0, -1).finished();
  EXPECT_THROW(templateRpi(A + B * K, Polytope::symmetricBox(VectorXd::Ones(2)), box), pcmpc::NumericalError);
}

TEST(TubeCertificate, DetectsANonInvariantBoxAndAcceptsTheMrpiSet) {
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  const MatrixXd K = (MatrixXd(1, 2) << -0.2054, -0.7835).finished();
  const Polytope W = Polytope::symmetricBox(VectorXd::Ones(2));
  // the box of the mRPI set's bounding box is not invariant along the diagonal of A_K's image
  const auto small = pcmpc::tube::certify(Polytope::symmetricBox((VectorXd(2) << 5, 2).finished()), A + B * K, W);
  EXPECT_FALSE(small.robustlyInvariant);
  EXPECT_GT(small.failingFacets, 0);
  EXPECT_GT(small.worstExcess, 0.0);
  const MrpiOuter F(A + B * K, W, {1e-2, 5000});
  const auto ok = pcmpc::tube::certify(F.polytope(), A + B * K, W);
  EXPECT_TRUE(ok.robustlyInvariant) << ok.worstExcess;
  EXPECT_EQ(ok.failingFacets, 0);
}

TEST(Mrpi, TripleIntegratorExplicitTubeIsBoundedAndCertified) {
  // the system on which the hull route failed ("the set is unbounded: polytope in R^3")
  const Triple t;
  const MrpiOuter F(t.AK, t.W, {0.01, 5000});
  const Polytope E = F.polytope();
  EXPECT_TRUE(E.isBounded());
  const auto cert = pcmpc::tube::certify(E, t.AK, t.W);
  EXPECT_TRUE(cert.robustlyInvariant) << cert.worstExcess << " at " << cert.failingFacets << " facets";
  // the explicit set and the support function agree along the axes
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(E.support(VectorXd::Unit(3, i)), F.support(VectorXd::Unit(3, i)), 1e-6);
}

// The certificate is of robust invariance, A_K E (+) W subset E: a set that is invariant for
// e+ = A_K e alone but too small for W is refused. 0.9 F (F the mRPI outer approximation) maps
// into itself under A_K (checked at its vertices), yet a worst-case disturbance sequence from the
// origin, w_i = sign((A_K^(s-1-i))' e1) for i < s, leaves it along e1 (its e1-extent is the minimal RPI
// set's, 9.1172, against 0.9 * 9.21).
TEST(TubeCertificate, RefusesASetThatIsInvariantWithoutTheDisturbanceOnly) {
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  const MatrixXd K = (MatrixXd(1, 2) << -0.2054, -0.7835).finished();
  const MatrixXd AK = A + B * K;
  const Polytope W = Polytope::symmetricBox(VectorXd::Ones(2));
  const MrpiOuter F(AK, W, {1e-2, 5000});
  const Polytope E = F.polytope().scale(0.9);
  const MatrixXd V = E.vertices();
  for (Eigen::Index j = 0; j < V.cols(); ++j) ASSERT_TRUE(E.contains(AK * V.col(j), 1e-9)) << "0.9 F is A_K-invariant";
  const int s = 60;
  VectorXd e = VectorXd::Zero(2);
  for (int i = 0; i < s; ++i) {
    VectorXd c = VectorXd::Unit(2, 0);
    for (int p = 0; p < s - 1 - i; ++p) c = AK.transpose() * c;
    e = AK * e + c.unaryExpr([](double x) { return x >= 0 ? 1.0 : -1.0; });
  }
  ASSERT_FALSE(E.contains(e, 1e-6)) << "the disturbed error " << e.transpose() << " should leave 0.9 F";
  const auto robust = pcmpc::tube::certify(E, AK, W);
  EXPECT_FALSE(robust.robustlyInvariant);
  EXPECT_GT(robust.failingFacets, 0);
  EXPECT_GT(robust.worstExcess, 0.0);
  const auto nominal = pcmpc::tube::certify(E, AK, Polytope::point(VectorXd::Zero(2)));
  EXPECT_TRUE(nominal.robustlyInvariant) << nominal.worstExcess;
}
