// Unit: framework/model/continuous -- CVODES (with sensitivities) and RK4 discretisations.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "model/continuous.hpp"
#include "plugin/registry.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;

namespace {
// dx/dt = Ac x + Bc u, written as an AutoDiff continuous model.
class LinearOde final : public model::AutoDiffContinuousModel<LinearOde, 3, 2> {
 public:
  LinearOde(MatrixXd A, MatrixXd B) : A_(std::move(A)), B_(std::move(B)) {}
  std::string name() const override { return "linear-ode"; }
  template <class S>
  void dynamics(const Eigen::Matrix<S, 3, 1>& x, const Eigen::Matrix<S, 2, 1>& u, Eigen::Matrix<S, 3, 1>& dx) const {
    for (int i = 0; i < 3; ++i) {
      dx(i) = S(0.0);
      for (int j = 0; j < 3; ++j) dx(i) += A_(i, j) * x(j);
      for (int j = 0; j < 2; ++j) dx(i) += B_(i, j) * u(j);
    }
  }
  MatrixXd A_, B_;
};

const MatrixXd kA = (MatrixXd(3, 3) << -0.5, 1.0, 0.2, -1.0, -0.3, 0.0, 0.4, 0.1, -0.8).finished();
const MatrixXd kB = (MatrixXd(3, 2) << 1.0, 0.0, 0.5, 1.0, 0.0, -1.0).finished();
}  // namespace

TEST(Continuous, CvodesMatchesTheMatrixExponential) {
  auto ode = std::make_shared<LinearOde>(kA, kB);
  const double Ts = 0.7;
  auto m = model::makeCvodesModel(ode, Ts, {1e-12, 1e-12, 100000});
  // ZOH by the exponential of the augmented matrix [[A B]; [0 0]] Ts
  MatrixXd M = MatrixXd::Zero(5, 5);
  M.topLeftCorner(3, 3) = kA * Ts;
  M.topRightCorner(3, 2) = kB * Ts;
  const MatrixXd E = M.exp();
  const MatrixXd Ad = E.topLeftCorner(3, 3), Bd = E.topRightCorner(3, 2);
  auto d = m->createData();
  for (int k = 0; k < 5; ++k) {
    const VectorXd x = VectorXd::Random(3) * 3, u = VectorXd::Random(2);
    m->calcDiff(*d, x, u);
    EXPECT_LT((d->xnext - (Ad * x + Bd * u)).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LT((d->Fx - Ad).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LT((d->Fu - Bd).lpNorm<Eigen::Infinity>(), 1e-8);
    m->calc(*d, x, u);  // the same integrator, re-initialised, without sensitivities
    EXPECT_LT((d->xnext - (Ad * x + Bd * u)).lpNorm<Eigen::Infinity>(), 1e-8);
  }
}

TEST(Continuous, CartPoleSensitivitiesMatchCentralDifferences) {
  auto m = plugin::Registry().create<model::Model>("cart-pole", {{"Ts", 0.1}});
  auto d = m->createData();
  const VectorXd x = (VectorXd(4) << 0.1, 0.3, -0.2, 0.5).finished(), u = VectorXd::Constant(1, 0.7);
  m->calcDiff(*d, x, u);
  const MatrixXd Fx = d->Fx, Fu = d->Fu;
  const double h = 1e-5;
  for (int j = 0; j < 4; ++j) {
    const VectorXd e = VectorXd::Unit(4, j) * h;
    const VectorXd col = (m->step(x + e, u) - m->step(x - e, u)) / (2 * h);
    EXPECT_LT((col - Fx.col(j)).lpNorm<Eigen::Infinity>(), 1e-6) << "column " << j;
  }
  const VectorXd du = VectorXd::Constant(1, h);
  EXPECT_LT(((m->step(x, u + du) - m->step(x, u - du)) / (2 * h) - Fu.col(0)).lpNorm<Eigen::Infinity>(), 1e-6);
}

// The Adams family and sensitivities outside the error test are other ways to the same map: each
// agrees with a BDF run at tolerance 1e-13, states and sensitivities.
TEST(Continuous, CvodesMethodsAgreeWithATightReference) {
  auto ref = plugin::Registry().create<model::Model>("cart-pole", {{"Ts", 0.1}, {"rel_tol", 1e-13}, {"abs_tol", 1e-13}});
  auto dr = ref->createData();
  const VectorXd x = (VectorXd(4) << 0.1, 0.3, -0.2, 0.5).finished(), u = VectorXd::Constant(1, 0.7);
  ref->calcDiff(*dr, x, u);
  for (const nlohmann::json& o : {nlohmann::json{{"method", "adams"}}, nlohmann::json{{"sensitivity_error_control", false}},
                                  nlohmann::json{{"method", "adams"}, {"sensitivity_error_control", false}}}) {
    SCOPED_TRACE(o.dump());
    nlohmann::json opts = o;
    opts["Ts"] = 0.1;
    auto m = plugin::Registry().create<model::Model>("cart-pole", opts);
    auto d = m->createData();
    for (int rep = 0; rep < 2; ++rep) {  // the second call runs the re-initialised integrator
      m->calcDiff(*d, x, u);
      EXPECT_LT((d->xnext - dr->xnext).lpNorm<Eigen::Infinity>(), 1e-8);
      EXPECT_LT((d->Fx - dr->Fx).lpNorm<Eigen::Infinity>(), 1e-6);
      EXPECT_LT((d->Fu - dr->Fu).lpNorm<Eigen::Infinity>(), 1e-6);
    }
  }
}

TEST(Continuous, Rk4ConvergesToCvodesAtFourthOrder) {
  const nlohmann::json base = {{"Ts", 0.2}};
  auto ref = plugin::Registry().create<model::Model>("cart-pole", base);
  const VectorXd x = (VectorXd(4) << 0.0, 0.4, 0.3, -0.6).finished(), u = VectorXd::Constant(1, 1.5);
  const VectorXd xr = ref->step(x, u);
  double prev = 0;
  for (int sub : {2, 4, 8, 16}) {
    auto rk = plugin::Registry().create<model::Model>("cart-pole", {{"Ts", 0.2}, {"integrator", "rk4"}, {"substeps", sub}});
    const double err = (rk->step(x, u) - xr).lpNorm<Eigen::Infinity>();
    if (prev > 0) {
      EXPECT_GT(prev / err, 12.0) << "substeps " << sub;  // 2^4 = 16 for a fourth-order method
      EXPECT_LT(prev / err, 20.0) << "substeps " << sub;
    }
    prev = err;
  }
  // RK4's Jacobians are the derivative of its own map
  auto rk = plugin::Registry().create<model::Model>("cart-pole", {{"Ts", 0.2}, {"integrator", "rk4"}, {"substeps", 8}});
  auto d = rk->createData();
  rk->calcDiff(*d, x, u);
  const double h = 1e-6;
  for (int j = 0; j < 4; ++j) {
    const VectorXd e = VectorXd::Unit(4, j) * h;
    EXPECT_LT(((rk->step(x + e, u) - rk->step(x - e, u)) / (2 * h) - d->Fx.col(j)).lpNorm<Eigen::Infinity>(), 1e-7);
  }
}
