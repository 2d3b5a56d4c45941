// Unit: tube/model_error (sampled bounds on what a linear tube analysis of a nonlinear model
// leaves out), against closed forms.
#include <gtest/gtest.h>

#include <cmath>

#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "tube/model_error.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;

namespace {
std::shared_ptr<model::Model> load(const std::string& name, nlohmann::json o = nlohmann::json::object()) {
  return plugin::Registry().create<model::Model>(name, o);
}
}  // namespace

// x2+ = a sin(x1) + b u: J - J(0) has the one entry a (cos x1 - 1), whose largest magnitude over
// |x1| <= c is a (1 - cos c), at the corners (which are sampled).
TEST(ModelError, JacobianDeviationOfTheSineModelIsTheClosedForm) {
  const double a = 1.3, c = 1.2;
  const auto f = load("cs2-sine", {{"a", a}, {"b", 0.7}});
  const auto [A, B] = f->linearize(VectorXd::Zero(2), VectorXd::Zero(1));
  const MatrixXd M = tube::jacobianDeviationBound(*f, A, B, VectorXd::Constant(2, -c), VectorXd::Constant(2, c), VectorXd::Constant(1, -2),
                                                  VectorXd::Constant(1, 2));
  ASSERT_EQ(M.rows(), 2);
  ASSERT_EQ(M.cols(), 3);
  MatrixXd expected = MatrixXd::Zero(2, 3);
  expected(1, 0) = a * (1 - std::cos(c));
  EXPECT_LT((M - expected).cwiseAbs().maxCoeff(), 1e-9) << M;
}

// The sampled bound's maximum inside the box, not at a corner: x2+ = sin(x1) + 0.7 u against the
// linear x2+ = 0.7 u differs by |sin x1|, whose largest value over |x1| <= 3 is 1, at x1 = pi/2
// (the corners give only sin 3 = 0.14). The uniform samples must find it, and never exceed it.
TEST(ModelError, TheDifferenceBoundFindsAnInteriorMaximum) {
  const auto f = load("cs2-sine", {{"a", 1.0}, {"b", 0.7}});
  const auto g = load("linear", {{"A", {{0, 1}, {0, 0}}}, {"B", {{0}, {0.7}}}});
  const VectorXd d = tube::modelDifferenceBound(*f, *g, VectorXd::Constant(2, -3), VectorXd::Constant(2, 3), VectorXd::Constant(1, -1),
                                                VectorXd::Constant(1, 1));
  EXPECT_EQ(d(0), 0.0);
  EXPECT_LE(d(1), 1.0);
  EXPECT_GT(d(1), 1.0 - 1e-4) << "the interior maximum was missed";
}

TEST(ModelError, ALinearModelHasNoJacobianDeviation) {
  const auto f = load("double-integrator");
  const auto [A, B] = f->linearize(VectorXd::Zero(2), VectorXd::Zero(1));
  const MatrixXd M = tube::jacobianDeviationBound(*f, A, B, VectorXd::Constant(2, -5), VectorXd::Constant(2, 5), VectorXd::Constant(1, -1),
                                                  VectorXd::Constant(1, 1));
  EXPECT_EQ(M.cwiseAbs().maxCoeff(), 0.0);
}

// Two linear models that differ in B by dB: |f - g| = |dB u|, largest at |u| = u_max.
TEST(ModelError, DifferenceOfTwoLinearModelsIsTheInputTerm) {
  const auto f = load("linear", {{"A", {{1, 0.1}, {0, 1}}}, {"B", {{0.005}, {0.1}}}});
  const auto g = load("linear", {{"A", {{1, 0.1}, {0, 1}}}, {"B", {{0.006}, {0.08}}}});
  const VectorXd d = tube::modelDifferenceBound(*f, *g, VectorXd::Constant(2, -3), VectorXd::Constant(2, 3), VectorXd::Constant(1, -2),
                                                VectorXd::Constant(1, 2));
  EXPECT_NEAR(d(0), 0.001 * 2, 1e-12);
  EXPECT_NEAR(d(1), 0.02 * 2, 1e-12);
}

// The cart-pole's RK4 discretisation (10 steps per sample) against CVODES: both are accurate to
// ~1e-9, so their difference over the example's box is tiny next to its W (1e-3).
TEST(ModelError, Rk4AndCvodesCartPolesAgreeOverTheExampleBox) {
  const auto f = load("cart-pole");
  const auto g = load("cart-pole", {{"integrator", "rk4"}, {"substeps", 10}});
  tube::SamplingOptions o;
  o.samples = 200;
  const VectorXd lo = (VectorXd(4) << -5, -0.1, -2, -0.5).finished();
  const VectorXd d = tube::modelDifferenceBound(*f, *g, lo, -lo, VectorXd::Constant(1, -5), VectorXd::Constant(1, 5), o);
  EXPECT_GT(d.maxCoeff(), 0.0);
  EXPECT_LT(d.maxCoeff(), 1e-7) << d.transpose();
}

TEST(ModelError, UnboundedBoxesAreRefused) {
  const auto f = load("double-integrator");
  EXPECT_THROW(tube::modelDifferenceBound(*f, *f, VectorXd::Constant(2, -INFINITY), VectorXd::Constant(2, 1), VectorXd::Constant(1, -1),
                                          VectorXd::Constant(1, 1)),
               Error);
}
