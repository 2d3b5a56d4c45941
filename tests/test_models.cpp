// Unit: the model plugins (linear, double-integrator, cs2-sine) and framework/model helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "model/model.hpp"
#include "json/json.hpp"
#include "plugin/registry.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;

namespace {
std::shared_ptr<model::Model> load(const std::string& name, nlohmann::json o = nlohmann::json::object()) {
  return plugin::Registry().create<model::Model>(name, o);
}

// Independent central differences with a fixed step (not the model's own fallback).
void checkJacobians(const model::Model& m, std::mt19937& rng, double tol) {
  std::uniform_real_distribution<double> ud(-3, 3);
  auto d = m.createData();
  for (int k = 0; k < 50; ++k) {
    const VectorXd x = VectorXd::NullaryExpr(m.nx(), [&] { return ud(rng); });
    const VectorXd u = VectorXd::NullaryExpr(m.nu(), [&] { return ud(rng); });
    m.calcDiff(*d, x, u);
    const double h = 1e-6;
    for (int j = 0; j < m.nx(); ++j) {
      const VectorXd e = VectorXd::Unit(m.nx(), j) * h;
      const VectorXd col = (m.step(x + e, u) - m.step(x - e, u)) / (2 * h);
      EXPECT_LT((col - d->Fx.col(j)).lpNorm<Eigen::Infinity>(), tol) << m.name() << " df/dx col " << j;
    }
    for (int j = 0; j < m.nu(); ++j) {
      const VectorXd e = VectorXd::Unit(m.nu(), j) * h;
      const VectorXd col = (m.step(x, u + e) - m.step(x, u - e)) / (2 * h);
      EXPECT_LT((col - d->Fu.col(j)).lpNorm<Eigen::Infinity>(), tol) << m.name() << " df/du col " << j;
    }
  }
}
}  // namespace

TEST(Models, LinearModelFromJsonMatrices) {
  auto m = load("linear", {{"A", {{1, 2}, {3, 4}}}, {"B", {{1}, {0}}}});
  EXPECT_EQ(m->nx(), 2);
  EXPECT_EQ(m->nu(), 1);
  const VectorXd xn = m->step((VectorXd(2) << 1, 1).finished(), VectorXd::Constant(1, 2.0));
  EXPECT_DOUBLE_EQ(xn(0), 5);
  EXPECT_DOUBLE_EQ(xn(1), 7);
  ASSERT_TRUE(m->structure().has_value());
  EXPECT_TRUE(m->structure()->linear);
  EXPECT_EQ(m->jacobianKind(), model::JacobianKind::Analytic);
}

TEST(Models, LinearModelRejectsWrongShapesWithPointer) {
  try {
    load("linear", {{"A", {{1, 2}, {3, 4}}}, {"B", {{1}, {0}, {2}}}});
    FAIL();
  } catch (const pcmpc::ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/B");
    EXPECT_NE(std::string(e.what()).find("expected 2 rows (any number of columns), got 3x1"), std::string::npos) << e.what();
  }
}

TEST(Models, DoubleIntegratorIsThePapersSystem) {
  auto m = load("double-integrator");
  const auto [A, B] = m->linearize(VectorXd::Zero(2), VectorXd::Zero(1));
  EXPECT_TRUE(A.isApprox((MatrixXd(2, 2) << 1, 1, 0, 1).finished()));
  EXPECT_TRUE(B.isApprox((MatrixXd(2, 1) << 0, 1).finished()));
  auto exact = load("double-integrator", {{"Ts", 0.1}, {"exact", true}});
  EXPECT_NEAR(exact->linearize(VectorXd::Zero(2), VectorXd::Zero(1)).second(0, 0), 0.005, 1e-15);
}

TEST(Models, JacobiansAgreeWithFiniteDifferences) {
  std::mt19937 rng(1);
  checkJacobians(*load("cs2-sine"), rng, 1e-7);
  checkJacobians(*load("double-integrator"), rng, 1e-7);
  checkJacobians(*load("linear", {{"A", {{0.5, 1, 0}, {0, 0.2, 1}, {1, 0, 0}}}, {"B", {{1, 0}, {0, 1}, {1, 1}}}}), rng, 1e-7);
}

TEST(Models, Cs2SineDynamicsAndStructure) {
  auto m = load("cs2-sine");
  EXPECT_EQ(m->jacobianKind(), model::JacobianKind::AutoDiff);
  const VectorXd x = (VectorXd(2) << 1.2, -0.3).finished();
  const VectorXd xn = m->step(x, VectorXd::Constant(1, 0.2));
  EXPECT_DOUBLE_EQ(xn(0), -0.3);
  EXPECT_DOUBLE_EQ(xn(1), std::sin(1.2) + 0.2);
  const auto s = m->structure();
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->linear);
  EXPECT_DOUBLE_EQ(s->A(1, 0), 0.46);
  // g(0) = 0 and the linearisation at the origin is [0 1; 1 0]
  const auto [A, B] = m->linearize(VectorXd::Zero(2), VectorXd::Zero(1));
  EXPECT_NEAR(A(1, 0), 1.0, 1e-14);
  EXPECT_NEAR(B(1, 0), 1.0, 1e-14);
}

TEST(Models, Cs2ModelErrorBoundsOfDesignNotes) {
  // g(x) = sin(x1) - 0.46 x1. On |x1| <= 2.37 its interior extremum is 0.3852 (at cos x1 = 0.46) and
  // its value at the end of the interval is |g(2.37)| = 0.3929: the paper's 0.4 holds there (the
  // design notes quote only the interior extremum). On |x1| <= 4 pi / 3 the bound is 2.79.
  auto m = load("cs2-sine");
  const MatrixXd A = m->structure()->A;
  const auto small = model::estimateNonlinearity(*m, A, VectorXd::Constant(2, -2.37), VectorXd::Constant(2, 2.37), 401);
  const double xc = std::acos(0.46);
  EXPECT_NEAR(std::sin(xc) - 0.46 * xc, 0.3852, 1e-4);
  EXPECT_NEAR(small.maxAbs(1), std::max(std::sin(xc) - 0.46 * xc, std::abs(std::sin(2.37) - 0.46 * 2.37)), 1e-4);
  EXPECT_LT(small.maxAbs(1), 0.4);
  EXPECT_NEAR(small.maxAbs(0), 0.0, 1e-15);
  const double r = 4 * M_PI / 3;
  const auto big = model::estimateNonlinearity(*m, A, VectorXd::Constant(2, -r), VectorXd::Constant(2, r), 401);
  EXPECT_NEAR(big.maxAbs(1), std::abs(std::sin(r) - 0.46 * r), 1e-3);
  EXPECT_NEAR(big.maxAbs(1), 2.79, 0.01);
  // Lipschitz constant of g: max |cos(x1) - 0.46| = 1.46
  EXPECT_NEAR(big.lipschitz, 1.46, 0.02);
}

// model::jacobianDisagreement (what `pcmpc check-model` reports): exact Jacobians agree with central
// differences, and a Jacobian with one wrong entry is found.
TEST(Models, JacobianDisagreementFindsAWrongEntry) {
  class WrongJacobian final : public model::LinearModel {
   public:
    using LinearModel::LinearModel;
    void calcDiff(model::ModelData& d, const VectorXd& x, const VectorXd& u) const override {
      LinearModel::calcDiff(d, x, u);
      d.Fx(1, 0) += 0.01;  // the truth is A(1, 0) = 0
    }
  };
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished(), B = (MatrixXd(2, 1) << 0, 1).finished();
  EXPECT_LT(model::jacobianDisagreement(model::LinearModel(A, B), VectorXd::Constant(2, 3.0)), 1e-8);
  const double wrong = model::jacobianDisagreement(WrongJacobian(A, B), VectorXd::Constant(2, 3.0));
  EXPECT_NEAR(wrong, 0.01 / (1 + 1), 1e-6);  // |0.01| / (1 + |column 0|_inf), column 0 of A = [1; 0]
}
