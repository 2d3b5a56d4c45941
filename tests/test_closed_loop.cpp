// Unit: framework/sim -- the closed loop of any hierarchy::Controller and the disturbance
// sequences, checked against a simulation written out here.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "hierarchy/controller.hpp"
#include "model/model.hpp"
#include "sim/closed_loop.hpp"
#include "sim/disturbance.hpp"
#include "util/error.hpp"

using namespace pcmpc;
using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::VectorXd;

namespace {

// A controller that is no stack: u = K x, written against the interface alone. It throws at
// step `failAt` (a fault) when failAt >= 0.
class Feedback final : public hierarchy::Controller {
 public:
  explicit Feedback(MatrixXd K, long failAt = -1) : K_(std::move(K)), failAt_(failAt) { reset(); }
  const std::string& name() const override { return name_; }
  void reset() override {
    stats_.assign(1, hierarchy::LevelStats{});
    stats_[0].name = "feedback";
    stats_[0].tubeViolations = 0;
  }
  void step(long k, const VectorXd& x, hierarchy::StepRecord& rec) override {
    if (k == failAt_) throw Error("the sensor failed");
    rec.k = k;
    rec.u = K_ * x;
    rec.z = x;
    rec.levelMs.assign(1, 0.0);
    rec.tubeViolation.assign(1, 0.0);
    stats_[0].solveMs.push_back(0.0);
    ++stats_[0].solves;
  }
  const std::vector<hierarchy::LevelStats>& stats() const override { return stats_; }
  const std::vector<long>& phaseSwitchSteps() const override { return switches_; }
  int triggeredResolves() const override { return 0; }
  int deferredHandovers() const override { return 0; }
  bool nominalInTerminal(const VectorXd& z) const override { return z.norm() < 1.0; }
  bool converged(const VectorXd& x, const sets::Polytope&) const override { return x.norm() < 1.0; }
  std::vector<hierarchy::TubeGuarantee> tubeGuarantees() const override { return {{"feedback", {tube::Guarantee::None, "no tube"}}}; }

 private:
  std::string name_ = "feedback";
  MatrixXd K_;
  long failAt_;
  std::vector<hierarchy::LevelStats> stats_;
  std::vector<long> switches_;
};

// The double integrator x+ = [1 1; 0 1] x + [0; 1] u, |u| <= 1, velocity >= -1: u = K x from
// x0 = (5, 0) saturates and leaves the velocity bound for a while.
struct Plant {
  MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  MatrixXd K = (MatrixXd(1, 2) << -0.5, -1.2).finished();
  design::System sys;
  Plant() {
    sys.model = std::make_shared<model::LinearModel>(A, B);
    sys.X = sets::Polytope::box(Vector2d(-10, -1), Vector2d(10, 10));
    sys.U = sets::Polytope::box(VectorXd::Constant(1, -1), VectorXd::Constant(1, 1));
    sys.W = sets::Polytope::box(Vector2d(-0.1, -0.05), Vector2d(0.1, 0.05));
    sys.Q = (MatrixXd(2, 2) << 2, 0, 0, 1).finished();
    sys.R = MatrixXd::Constant(1, 1, 3.0);
  }
};

}  // namespace

TEST(ClosedLoop, DrivesAnyControllerAndCountsAsAnIndependentSimulation) {
  const Plant p;
  Feedback c(p.K);
  sim::DisturbanceSpec spec;
  spec.seed = 11;
  const int steps = 40;
  const MatrixXd w = sim::makeDisturbance(spec, p.sys.W, steps, "");
  const sim::RunResult r = sim::runClosedLoop(c, p.sys, Vector2d(5, 0), w);

  // the same loop written out: commanded u = K x, saturated to |u| <= 1, x+ = A x + B u + w
  VectorXd x = Vector2d(5, 0);
  double cost = 0, maxState = 0, maxInput = 0, maxExcess = 0;
  int stateSteps = 0, inputSteps = 0, anySteps = 0, saturations = 0;
  for (int k = 0; k < steps; ++k) {
    const double u = (p.K * x)(0);
    const double dx = std::max({0.0, x(0) - 10, -10 - x(0), x(1) - 10, -1 - x(1)});
    const double du = std::max(0.0, std::abs(u) - 1);
    stateSteps += dx > sim::kViolationTolerance;
    inputSteps += du > sim::kViolationTolerance;
    anySteps += std::max(dx, du) > sim::kViolationTolerance;
    maxState = std::max(maxState, dx);
    maxInput = std::max(maxInput, du);
    const double us = std::clamp(u, -1.0, 1.0);
    if (std::abs(u - us) > 1e-9) ++saturations, maxExcess = std::max(maxExcess, std::abs(u - us));
    cost += x.dot(p.sys.Q * x) + us * p.sys.R(0, 0) * us;
    x = p.A * x + p.B * us + w.col(k);
  }
  const double dxf = std::max({0.0, x(0) - 10, -10 - x(0), x(1) - 10, -1 - x(1)});
  stateSteps += dxf > sim::kViolationTolerance;
  anySteps += dxf > sim::kViolationTolerance;

  const sim::RunSummary& s = r.summary;
  ASSERT_TRUE(r.summary.complete) << r.summary.error;
  ASSERT_GT(saturations, 0);  // the example exercises what it counts
  ASSERT_GT(stateSteps, 0);
  EXPECT_EQ(s.steps, steps);
  EXPECT_EQ(s.controller, "feedback");
  EXPECT_NEAR(s.totalCost, cost, 1e-12 * cost);
  EXPECT_LT((s.finalState - x).lpNorm<Eigen::Infinity>(), 1e-12);
  EXPECT_EQ(s.inputSaturations, saturations);
  EXPECT_NEAR(s.maxInputExcess, maxExcess, 1e-12);
  EXPECT_EQ(s.stateViolationSteps, stateSteps);
  EXPECT_EQ(s.inputViolationSteps, inputSteps);
  EXPECT_EQ(s.constraintViolationSteps, anySteps);
  EXPECT_NEAR(s.maxStateViolation, std::max(maxState, dxf), 1e-12);
  EXPECT_NEAR(s.maxInputViolation, maxInput, 1e-12);
  EXPECT_EQ(s.converged, x.norm() < 1.0);
  // the controller's own counts and guarantees are the summary's
  ASSERT_EQ(s.levels.size(), 1u);
  EXPECT_EQ(s.levels[0].name, "feedback");
  EXPECT_EQ(s.levels[0].solveMs.count, static_cast<size_t>(steps));
  EXPECT_EQ(s.perIteration.count, static_cast<size_t>(steps));
  ASSERT_EQ(s.tubeGuarantees.size(), 1u);
  EXPECT_EQ(s.tubeGuarantees[0].guarantee.state, tube::Guarantee::None);
  EXPECT_EQ(s.tubeGuarantees[0].guarantee.note, "no tube");
  // the records: the applied (saturated) input and the stage costs that sum to the total
  ASSERT_EQ(r.steps.size(), static_cast<size_t>(steps));
  double sum = 0;
  for (const auto& st : r.steps) {
    EXPECT_LE(std::abs(st.u(0)), 1.0);
    sum += st.stageCost;
  }
  EXPECT_NEAR(sum, cost, 1e-12 * cost);
}

TEST(ClosedLoop, AFaultEndsTheRunAndKeepsTheStepsBefore) {
  const Plant p;
  Feedback c(p.K, 7);
  sim::DisturbanceSpec spec;
  spec.kind = sim::DisturbanceSpec::Kind::Zero;
  const sim::RunResult r = sim::runClosedLoop(c, p.sys, Vector2d(5, 0), sim::makeDisturbance(spec, p.sys.W, 20, ""));
  EXPECT_FALSE(r.summary.complete);
  EXPECT_EQ(r.summary.error, "step 7: the sensor failed");
  EXPECT_EQ(r.steps.size(), 7u);
  EXPECT_EQ(r.summary.steps, 7);
}

TEST(ClosedLoop, AnInterruptStopsBetweenStepsWithoutAnError) {
  const Plant p;
  Feedback c(p.K);
  std::atomic<bool> stop{false};
  sim::DisturbanceSpec spec;
  const sim::RunResult r = sim::runClosedLoop(c, p.sys, Vector2d(5, 0), sim::makeDisturbance(spec, p.sys.W, 20, ""), &stop,
                                              [&](int done) { stop = done == 5; });
  EXPECT_FALSE(r.summary.complete);
  EXPECT_TRUE(r.summary.error.empty());
  EXPECT_EQ(r.summary.steps, 5);
}

TEST(Disturbance, EachKindStaysInWAndRepeatsWithItsSeed) {
  const sets::Polytope W = sets::Polytope::box(Vector2d(-0.1, 1.0), Vector2d(0.3, 2.0));
  using Kind = sim::DisturbanceSpec::Kind;
  sim::DisturbanceSpec uniform{Kind::Uniform, 4, ""}, vertices{Kind::Vertices, 4, ""}, zero{Kind::Zero, 4, ""}, other{Kind::Uniform, 5, ""};
  const MatrixXd u = sim::makeDisturbance(uniform, W, 500, ""), v = sim::makeDisturbance(vertices, W, 500, "");
  EXPECT_EQ(u, sim::makeDisturbance(uniform, W, 500, ""));
  EXPECT_NE(u, sim::makeDisturbance(other, W, 500, ""));
  EXPECT_TRUE(sim::makeDisturbance(zero, W, 10, "").isZero(0));
  for (int k = 0; k < 500; ++k) {
    EXPECT_TRUE(W.contains(u.col(k), 1e-12));
    EXPECT_LT(std::min(std::abs(v(0, k) + 0.1), std::abs(v(0, k) - 0.3)), 1e-15) << v(0, k);  // a corner
    EXPECT_LT(std::min(std::abs(v(1, k) - 1.0), std::abs(v(1, k) - 2.0)), 1e-15) << v(1, k);
  }
  // uniform: the sample mean of each coordinate near the box's centre (500 draws: 5 sigma)
  EXPECT_NEAR(u.row(0).mean(), 0.1, 5 * 0.4 / std::sqrt(12.0 * 500));
  EXPECT_NEAR(u.row(1).mean(), 1.5, 5 * 1.0 / std::sqrt(12.0 * 500));
}

TEST(Disturbance, AFileIsReadRowByRowAndABadCellIsNamedByItsLine) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "pcmpc-test-disturbance";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "w.csv") << "w1,w2\n0.5,-1\n# a comment\n0.25,2\n";
  std::ofstream(dir / "bad.csv") << "0.5,-1\n0.25,x\n";
  const sets::Polytope W = sets::Polytope::box(Vector2d(-1, -2), Vector2d(1, 2));
  sim::DisturbanceSpec spec{sim::DisturbanceSpec::Kind::File, 0, "w.csv"};
  EXPECT_EQ(sim::makeDisturbance(spec, W, 2, dir.string()), (MatrixXd(2, 2) << 0.5, 0.25, -1, 2).finished());
  try {
    sim::makeDisturbance(spec, W, 3, dir.string());
    ADD_FAILURE() << "a file shorter than the run was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("holds 2 disturbance rows, the run needs 3"), std::string::npos) << e.what();
  }
  spec.file = "bad.csv";
  try {
    sim::makeDisturbance(spec, W, 2, dir.string());
    ADD_FAILURE() << "a bad cell was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2: 'x' is not a number"), std::string::npos) << e.what();
  }
}
