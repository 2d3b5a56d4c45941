// Unit: framework/hierarchy/stack -- the asynchronous Parent ("async" on the top Parent of a
// bi-level stack): its worker's plans carry the measurements (they are anchored to the Child's
// prediction, not to the Parent's own old plan), and every adopted plan meets Theorem 2's premise.
//
// Independence. The same stack is run three ways on one disturbance sequence: synchronous, async
// with every plan adopted (wait), and async with every plan late (a budget no solve meets: never
// adopted, the old plan kept until a forced or covering re-solve). If the worker's plans carried
// nothing measured (a plan made from the old plan alone returns that plan's tail, by the principle
// of optimality), the adopted and the never-adopted runs would be the same trajectory; the test
// requires them to differ; with d = 1 the asynchronous plans are the synchronous ones. The premise (the Child's prediction for the adoption step lies in the new
// plan's tube) is checked here from the plans after each adoption, not taken from the stack's count.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "config/hierarchy.hpp"
#include "hierarchy/stack.hpp"
#include "sim/closed_loop.hpp"
#include "sim/disturbance.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

json::Json example(const std::string& file) { return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/" + file); }

struct Runs {
  sim::RunResult sync, adopted, late;
};

Runs runThree(const std::string& file, int delay, int steps) {
  json::Json cfg = example(file);
  json::Json pc = cfg["controllers"]["parent-child"];
  json::Json a = pc, l = pc;
  a["levels"][0]["async"] = {{"delay", delay}};
  l["levels"][0]["async"] = {{"delay", delay}, {"budget_ms", 1e-9}};  // every plan late
  cfg["controllers"] = json::Json{{"parent-child", pc}, {"adopted", a}, {"late", l}};
  cfg["simulation"]["steps"] = steps;
  config::Setup s = config::loadSetup(cfg, "");
  const MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, steps, "");
  Runs r;
  for (auto& c : s.controllers) {
    sim::RunResult res = sim::runClosedLoop(*c.controller, s.system, s.simulation.x0, w);
    EXPECT_TRUE(res.summary.complete) << c.name << ": " << res.summary.error;
    (c.name == "parent-child" ? r.sync : c.name == "adopted" ? r.adopted : r.late) = std::move(res);
  }
  return r;
}

double maxDifference(const sim::RunResult& a, const sim::RunResult& b) {
  return (a.x - b.x).lpNorm<Eigen::Infinity>() / (1.0 + a.x.lpNorm<Eigen::Infinity>());
}

Runs expectPlansCarryTheMeasurements(const std::string& file, int delay, int steps) {
  SCOPED_TRACE(file + ", delay " + std::to_string(delay));
  Runs r = runThree(file, delay, steps);
  const auto& a = r.adopted.summary.async;
  const auto& l = r.late.summary.async;
  EXPECT_GT(a.adopted, 0);
  EXPECT_EQ(l.adopted, 0);
  EXPECT_GT(l.late, 0);
  const double dAL = maxDifference(r.adopted, r.late), dAS = maxDifference(r.adopted, r.sync);
  std::printf("%s d=%d: adopted %d, rejected %d; |x_adopted - x_never| = %.3g, |x_adopted - x_sync| = %.3g (relative); costs: "
              "sync %.8g, adopted %.8g (%+.2f %%), never adopted %.8g (%+.2f %%)\n",
              file.c_str(), delay, a.adopted, a.rejected, dAL, dAS, r.sync.summary.totalCost, r.adopted.summary.totalCost,
              100 * (r.adopted.summary.totalCost / r.sync.summary.totalCost - 1), r.late.summary.totalCost,
              100 * (r.late.summary.totalCost / r.sync.summary.totalCost - 1));
  EXPECT_GT(dAL, 1e-6) << "adopting the worker's plans changed nothing: they carry no measurement";
  for (const sim::RunResult* run : {&r.sync, &r.adopted, &r.late}) {
    EXPECT_EQ(run->summary.constraintViolationSteps, 0);
    EXPECT_EQ(run->summary.inputSaturations, 0);
  }
  return r;
}

}  // namespace

TEST(AsyncParent, AdoptedPlansChangeTheClosedLoopCaseStudy1) { expectPlansCarryTheMeasurements("cs1-linear.json", 6, 80); }
// With d = 1 the plan for k + 1 is made after the Child's solve at k, anchored to z^C_{k+1|k}: the
// very problem the synchronous Parent solves at k + 1. So the closed loops agree to round-off.
TEST(AsyncParent, AdoptedPlansChangeTheClosedLoopCaseStudy1DelayOne) {
  const Runs r = expectPlansCarryTheMeasurements("cs1-linear.json", 1, 80);
  EXPECT_LT(maxDifference(r.adopted, r.sync), 1e-12) << "d = 1 solves the synchronous Parent's problems";
  EXPECT_EQ(r.adopted.summary.async.rejected, 0);
}
TEST(AsyncParent, AdoptedPlansChangeTheClosedLoopCaseStudy2) { expectPlansCarryTheMeasurements("cs2-nonlinear.json", 2, 40); }

// Theorem 2's premise at every adoption, checked from the outside: after each step at which a plan
// was adopted, the Child's plan of that step started inside the new Parent plan's tube, and no
// adopted plan is a forced synchronous solve's (those are counted apart).
TEST(AsyncParent, EveryAdoptedPlanHoldsTheChildsPredictionInItsTube) {
  json::Json cfg = example("cs1-linear.json");
  json::Json pc = cfg["controllers"]["parent-child"];
  pc["levels"][0]["async"] = {{"delay", 3}};
  cfg["controllers"] = json::Json{{"async", pc}};
  cfg["simulation"]["steps"] = 60;
  config::Setup s = config::loadSetup(cfg, "");
  auto& c = *s.controllers[0].controller;
  const MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, 60, "");
  c.reset();
  VectorXd x = s.simulation.x0;
  const sets::Polytope& EP = c.level(1).spec().tube.polytope;
  int adoptions = 0;
  hierarchy::StepRecord rec;
  for (long k = 0; k < 60; ++k) {
    const hierarchy::Plan childBefore = c.plans()[0];
    const int before = c.stats()[1].asyncAdopted;
    c.step(k, x, rec);
    if (c.stats()[1].asyncAdopted > before) {
      ++adoptions;
      const hierarchy::Plan& parent = c.plans()[1];
      ASSERT_TRUE(childBefore.covers(k, 0));
      ASSERT_EQ(parent.k0, k) << "an adopted plan starts at its adoption step";
      const double out = EP.distance(childBefore.state(k) - parent.state(k));
      EXPECT_LE(out, hierarchy::kTubeTolerance.at(childBefore.state(k), parent.state(k))) << "k = " << k;
    }
    x = s.system.model->step(x, rec.u) + w.col(k);
  }
  EXPECT_GT(adoptions, 0);
}
