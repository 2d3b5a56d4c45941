// Unit: the "sqp" nlp_solver plugin, against the "ipopt" plugin on the same Level problems
// (one formulation shared by both), and its real-time-iteration mode in closed loop.
#include <gtest/gtest.h>

#include <random>

#include "config/hierarchy.hpp"
#include "hierarchy/level.hpp"
#include "plugin/registry.hpp"
#include "solver/nlp.hpp"
#include "sim/closed_loop.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using json::Json;
using Eigen::VectorXd;

namespace {
Json file(const std::string& rel) { return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/" + rel); }

double planCost(const hierarchy::LevelSpec& s, const hierarchy::Plan& p) {
  double c = 0;
  for (int i = 0; i < p.v.cols(); ++i) {
    const VectorXd e = p.z.col(i) - s.target, dv = p.v.col(i) - s.vss;
    c += e.dot(s.Q * e) + dv.dot(s.R * dv);
  }
  const VectorXd eN = p.z.col(p.z.cols() - 1) - s.target;
  return c + eN.dot(s.P * eN);
}

// 200 random initial states: both solvers reach the same optimum, or both fail.
void compare(Json cfg, const std::string& controller, const VectorXd& halfBox, double solTol, const std::string& hessian) {
  cfg["controllers"][controller]["solver"] = {{"plugin", "sqp"}, {"options", {{"max_iterations", 200}}}};
  config::Setup a = config::loadSetup(cfg, "", {controller});
  cfg["controllers"][controller]["solver"] = {{"plugin", "ipopt"}, {"options", {{"tolerance", 1e-10}, {"max_iterations", 500}, {"hessian", hessian}}}};
  config::Setup b = config::loadSetup(cfg, "", {controller});
  hierarchy::Level la = a.controllers[0].controller->level(0), lb = b.controllers[0].controller->level(0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ud(-1, 1);
  int bothSolved = 0, bothFailed = 0, sqpOnlyFailed = 0;
  const int states = pcmpcTestCount(200, 20);
  for (int t = 0; t < states; ++t) {
    hierarchy::LevelRequest req;
    req.k = 0;
    req.anchor = halfBox.cwiseProduct(VectorXd::NullaryExpr(halfBox.size(), [&] { return ud(rng); }));
    const auto ra = la.solve(req), rb = lb.solve(req);
    if (ra.solved && rb.solved) {
      ++bothSolved;
      const double ca = planCost(la.spec(), ra.plan), cb = planCost(lb.spec(), rb.plan);
      EXPECT_LT(std::abs(ca - cb) / (1.0 + std::abs(cb)), 1e-6) << "state " << req.anchor.transpose();
      // solutions within solTol relative to their scale
      EXPECT_LT((ra.plan.z - rb.plan.z).lpNorm<Eigen::Infinity>() / (1.0 + rb.plan.z.lpNorm<Eigen::Infinity>()), solTol)
          << "state " << req.anchor.transpose();
      EXPECT_LT((ra.plan.v - rb.plan.v).lpNorm<Eigen::Infinity>() / (1.0 + rb.plan.v.lpNorm<Eigen::Infinity>()), solTol)
          << "state " << req.anchor.transpose();
    } else if (!ra.solved && !rb.solved) {
      ++bothFailed;
    } else if (!ra.solved && ra.infeasible) {
      ++sqpOnlyFailed;  // SQP reports infeasible where Ipopt finds a point (elastic mode should prevent it)
      ADD_FAILURE() << "only SQP reported infeasibility at " << req.anchor.transpose();
    } else {
      ADD_FAILURE() << "solvers disagree at " << req.anchor.transpose() << ": sqp " << ra.describe() << ", ipopt " << rb.describe();
    }
  }
  EXPECT_GT(bothSolved, states / 4);
  std::printf("%s: both solved %d, both failed %d, only SQP reported infeasible %d\n", controller.c_str(), bothSolved,
              bothFailed, sqpOnlyFailed);
}
}  // namespace

TEST(Sqp, AgreesWithIpoptOnCaseStudy2) {
  compare(file("examples/cs2-nonlinear.json"), "tmpc-extended", VectorXd::Constant(2, 2.0), 1e-5, "exact");
}

TEST(Sqp, AgreesWithIpoptOnTheContinuousCartPole) {
  // the continuous cart-pole discretised by RK4 here (CVODES-based Ipopt solves take ~1 s each;
  // the CVODES discretisation itself is tested in test_continuous)
  Json cfg = file("bench/cart-pole-solvers.json");
  cfg["system"]["model"]["options"]["integrator"] = "rk4";
  compare(cfg, "tmpc", (VectorXd(4) << 0.5, 0.2, 0.5, 0.5).finished(), 1e-5, "exact");
}

TEST(Sqp, RealTimeIterationKeepsCaseStudy2Feasible) {
  Json cfg = file("examples/cs2-nonlinear.json");
  cfg["controllers"]["parent-child"]["levels"][1]["solver"] = {{"plugin", "sqp"}, {"options", {{"max_iterations", 1}}}};
  config::Setup s = config::loadSetup(cfg, "", {"parent-child"});
  const Eigen::MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, "");
  const auto r = sim::runClosedLoop(*s.controllers[0].controller, s.system, s.simulation.x0, w);
  EXPECT_TRUE(r.summary.complete);
  EXPECT_EQ(r.summary.maxConstraintViolation(), 0.0);
  EXPECT_EQ(r.summary.inputSaturations, 0);
  EXPECT_TRUE(r.summary.converged);
}

namespace {
// min eps ((x1 - 1)^2 + x2^2) subject to x2 = x1^2: the closest point of the parabola to (1, 0),
// x1 with 2 (x1 - 1) + 4 x1^3 = 0 (x1 = 0.589754512...), whatever the scale eps of the cost.
class ScaledParabola final : public solver::NlpProblem {
 public:
  explicit ScaledParabola(double eps) : eps_(eps) {}
  Eigen::Index numVariables() const override { return 2; }
  Eigen::Index numConstraints() const override { return 1; }
  void bounds(VectorXd& xl, VectorXd& xu, VectorXd& gl, VectorXd& gu) const override {
    xl = VectorXd::Constant(2, -1e20);
    xu = VectorXd::Constant(2, 1e20);
    gl = gu = VectorXd::Zero(1);
  }
  double objective(const VectorXd& x) const override { return eps_ * ((x(0) - 1) * (x(0) - 1) + x(1) * x(1)); }
  void gradient(const VectorXd& x, VectorXd& g) const override { g = eps_ * (VectorXd(2) << 2 * (x(0) - 1), 2 * x(1)).finished(); }
  void constraints(const VectorXd& x, VectorXd& c) const override { c = VectorXd::Constant(1, x(1) - x(0) * x(0)); }
  void jacobian(const VectorXd& x, Eigen::MatrixXd& J) const override { J = (Eigen::MatrixXd(1, 2) << -2 * x(0), 1).finished(); }
  bool hessian(const VectorXd&, double sigma, const VectorXd& lambda, Eigen::MatrixXd& H) const override {
    H = sigma * eps_ * 2 * Eigen::MatrixXd::Identity(2, 2);
    H(0, 0) += lambda.size() ? -2 * lambda(0) : 0.0;
    return true;
  }

 private:
  double eps_;
};
}  // namespace

// The l1 merit's penalty follows the multipliers, not an absolute 1: a cost a thousand times
// smaller (an MPC near its target, cost ~1e-8) takes the same steps. With a penalty of at least 1
// the second-order violation of a full step (x2 - x1^2 off by d1^2) outweighed the cost's
// decrease, the line search cut every step to ~1e-3 of it, and the solve hit its iteration cap
// (the quadruple tank's TMPC: 76 fallbacks in 80 steps).
TEST(Sqp, ACostScaledDownTakesTheSameStepsAndConverges) {
  plugin::Registry reg;
  const double x1 = 0.5897545123014; // 2 (x1 - 1) + 4 x1^3 = 0
  std::vector<int> iterations;
  for (const double eps : {1.0, 1e-3}) {
    auto sqp = reg.create<solver::NlpSolver>("sqp", {{"max_iterations", 50}, {"hessian", "exact"}});
    const ScaledParabola p(eps);
    solver::NlpWarmStart ws;
    ws.x = (VectorXd(2) << 0.2, 0.04).finished();  // feasible, far from the optimum
    const solver::NlpResult r = sqp->solve(p, ws);
    ASSERT_EQ(r.status, solver::NlpStatus::Optimal) << "eps " << eps << ": " << solver::toString(r.status) << " after " << r.iterations;
    EXPECT_NEAR(r.x(0), x1, 1e-7) << eps;
    EXPECT_NEAR(r.x(1), x1 * x1, 1e-7) << eps;
    iterations.push_back(r.iterations);
  }
  EXPECT_LE(std::abs(iterations[0] - iterations[1]), 1) << iterations[0] << " vs " << iterations[1];
}

namespace {
// min (x - 2)^2 with the variable bound x <= 1 and no other constraint, started outside the bound
// (x = 1.5): the optimum is the bound, whose multiplier is 2 (d/dx at 1).
class BoundOnly final : public solver::NlpProblem {
 public:
  Eigen::Index numVariables() const override { return 1; }
  Eigen::Index numConstraints() const override { return 0; }
  void bounds(VectorXd& xl, VectorXd& xu, VectorXd& gl, VectorXd& gu) const override {
    xl = VectorXd::Constant(1, -1e20);
    xu = VectorXd::Constant(1, 1.0);
    gl.resize(0);
    gu.resize(0);
  }
  double objective(const VectorXd& x) const override { return (x(0) - 2) * (x(0) - 2); }
  void gradient(const VectorXd& x, VectorXd& g) const override { g = VectorXd::Constant(1, 2 * (x(0) - 2)); }
  void constraints(const VectorXd&, VectorXd& c) const override { c.resize(0); }
  void jacobian(const VectorXd&, Eigen::MatrixXd& J) const override { J.resize(0, 1); }
  bool hessian(const VectorXd&, double sigma, const VectorXd&, Eigen::MatrixXd& H) const override {
    H = Eigen::MatrixXd::Constant(1, 1, 2 * sigma);
    return true;
  }
};
}  // namespace

// The merit's penalty also covers the variable bounds' multipliers: restoring x <= 1 raises the cost
// by 0.75 and lowers the violation by 0.5, a decrease of the merit only with a penalty above the
// bound's multiplier 2 (with 1, or with the constraints' multipliers alone, every step was refused).
TEST(Sqp, AStartOutsideAVariableBoundIsRestoredWhenItsMultiplierExceedsOne) {
  plugin::Registry reg;
  auto sqp = reg.create<solver::NlpSolver>("sqp", {{"max_iterations", 50}, {"hessian", "exact"}});
  solver::NlpWarmStart ws;
  ws.x = VectorXd::Constant(1, 1.5);
  const solver::NlpResult r = sqp->solve(BoundOnly(), ws);
  ASSERT_EQ(r.status, solver::NlpStatus::Optimal) << solver::toString(r.status) << " after " << r.iterations;
  EXPECT_NEAR(r.x(0), 1.0, 1e-9);
  EXPECT_LE(r.iterations, 3);
}

// A real-time iteration's point (status one iteration) is applied rolled out through the model: the
// Child's plan is then a trajectory of its model to round-off (the SQP's own point after one
// iteration meets the dynamics only to its residual), and satisfies its rows, or the warm start is
// applied. Checked after every step of case study 2's stack while the Child plans under its Parent.
TEST(Sqp, ARealTimeIterationIsAppliedAsATrajectoryOfTheModel) {
  Json cfg = file("examples/cs2-nonlinear.json");
  cfg["controllers"]["parent-child"]["levels"][1]["solver"] = {{"plugin", "sqp"}, {"options", {{"max_iterations", 1}}}};
  config::Setup s = config::loadSetup(cfg, "", {"parent-child"});
  auto& c = *s.controllers[0].controller;
  const Eigen::MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, "");
  c.reset();
  Eigen::VectorXd x = s.simulation.x0;
  const model::Model& f = *c.level(0).spec().model;
  int checked = 0;
  hierarchy::StepRecord rec;
  for (long k = 0; k < s.simulation.steps; ++k) {
    c.step(k, x, rec);
    if (rec.phase == hierarchy::Phase::Parents && c.stats()[0].solves > 0) {
      const hierarchy::Plan& p = c.plans()[0];
      double dyn = 0.0;
      for (Eigen::Index i = 0; i + 1 < p.z.cols(); ++i)
        dyn = std::max(dyn, (p.z.col(i + 1) - f.step(p.z.col(i), p.v.col(i))).lpNorm<Eigen::Infinity>());
      EXPECT_LE(dyn, 1e-12 * (1.0 + p.z.lpNorm<Eigen::Infinity>())) << "k = " << k;
      ++checked;
    }
    x = s.system.model->step(x, rec.u) + w.col(k);
  }
  EXPECT_GT(checked, 2);
}
