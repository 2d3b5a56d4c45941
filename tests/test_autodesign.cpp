// autodesign::designHierarchy (`pcmpc design`): the start region's reading, the number of levels it
// chooses for case study 1's start regions, and every designed controller checked independently of
// the design's own ray-shooting LPs: its first QP solved from every start point (the QP solver, not
// an LP), closed-loop runs from the corners with 0 violations, 0 fallbacks and 0 tube exits, the
// stack rules (M_l < N_l - N_(l-1), nested periods, decisions within the budget's cap), and the
// TMPC baseline's horizon shortest by brute force (N - 1 fails from the worst point).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "autodesign/autodesign.hpp"
#include "campaign/montecarlo.hpp"
#include "config/hierarchy.hpp"
#include "sim/closed_loop.hpp"
#include "sim/disturbance.hpp"
#include "test_config.hpp"
#include "util/error.hpp"

namespace {

using pcmpc::autodesign::designHierarchy;
using pcmpc::autodesign::Outcome;
using pcmpc::autodesign::readStartRegion;
using pcmpc::autodesign::Request;
using pcmpc::json::Json;

std::string systemFile(const std::string& name) { return std::string(PCMPC_SOURCE_DIR) + "/examples/designed/systems/" + name + ".json"; }

Request request(const std::string& system, const std::string& start, double budgetMs = 200.0, int maxLevels = 4) {
  Request r;
  r.system = pcmpc::json::readFile(systemFile(system));
  r.baseDirectory = std::string(PCMPC_SOURCE_DIR) + "/examples/designed/systems";
  r.start = start;
  r.budgetMs = budgetMs;
  r.maxLevels = maxLevels;
  return r;
}

// Every start point, and 12 uniform points of the region's box the design did not check (seeded):
// the designed controller's first step solves its problem (no fallback, no infeasible solve), and a
// closed-loop run from it keeps X, U and every tube (uniform disturbance in W).
void expectStartsEverywhere(const Outcome& o, const std::string& controller) {
  pcmpc::config::Setup s = pcmpc::config::loadSetup(o.hierarchy, "", {controller});
  auto& c = *s.controllers.front().controller;
  std::vector<Eigen::VectorXd> starts = o.start.points;
  std::mt19937_64 g(20261224);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int i = 0; i < 12 && !o.start.fromFile; ++i) {
    Eigen::VectorXd p(o.start.lower.size());
    for (Eigen::Index j = 0; j < p.size(); ++j) p(j) = o.start.lower(j) + U(g) * (o.start.upper(j) - o.start.lower(j));
    starts.push_back(p);
  }
  for (size_t i = 0; i < starts.size(); ++i) {
    const Eigen::VectorXd& x0 = starts[i];
    pcmpc::sim::DisturbanceSpec d;
    d.seed = 7 + i;
    const Eigen::MatrixXd w = pcmpc::sim::makeDisturbance(d, s.system.W, s.simulation.steps, "");
    const pcmpc::sim::RunResult r = pcmpc::sim::runClosedLoop(c, s.system, x0, w);
    SCOPED_TRACE(controller + " from point " + std::to_string(i));
    EXPECT_TRUE(r.summary.complete);
    EXPECT_EQ(r.summary.fallbacks, 0);
    EXPECT_EQ(r.summary.infeasibleSolves, 0);
    EXPECT_EQ(r.summary.constraintViolationSteps, 0);
    EXPECT_EQ(r.summary.tubeViolations(), 0);
  }
}

// The rules between the levels of the designed stack, read from the file.
void expectStackRules(const Outcome& o, int decisionCap) {
  const Json& levels = o.hierarchy["controllers"]["designed"]["levels"];
  ASSERT_EQ(static_cast<int>(levels.size()), o.levels);
  for (size_t l = 0; l + 1 < levels.size(); ++l) {  // top first
    const Json& up = levels[l];
    const Json& low = levels[l + 1];
    const int N = up["horizon"], r = up["blocking"], M = up["update_every"];
    EXPECT_LE(N / r, decisionCap) << "level " << l;
    EXPECT_LT(M, N - low["horizon"].get<int>()) << "paper: M_l < N_l - N_(l-1)";
    if (low.contains("update_every")) {
      EXPECT_EQ(M % low["update_every"].get<int>(), 0) << "update periods nest";
    }
  }
}

// The message of the design's error ("no error" when it succeeds).
std::string designError(const Request& r) {
  try {
    designHierarchy(r);
  } catch (const pcmpc::Error& e) {
    return e.what();
  }
  return "no error";
}

#define EXPECT_MESSAGE(message, part) EXPECT_NE((message).find(part), std::string::npos) << (message)

TEST(StartRegion, BoxCornersAreDeduplicatedForDegenerateCoordinates) {
  const auto r = readStartRegion(R"({"lower": [1000, 0], "upper": [2700, 0]})", 2);
  ASSERT_EQ(r.points.size(), 2u);
  EXPECT_EQ(r.points[0], Eigen::Vector2d(1000, 0));
  EXPECT_EQ(r.points[1], Eigen::Vector2d(2700, 0));
  EXPECT_EQ(readStartRegion(R"({"lower": [0, 0, 0], "upper": [1, 2, 3]})", 3).points.size(), 8u);
  EXPECT_EQ(readStartRegion(R"({"lower": [5, 5], "upper": [5, 5]})", 2).points.size(), 1u);
}

TEST(StartRegion, CsvFileWithHeader) {
  const auto dir = std::filesystem::temp_directory_path() / "pcmpc-test-autodesign";
  std::filesystem::create_directories(dir);
  const std::string f = (dir / "starts.csv").string();
  std::ofstream(f) << "position,velocity\n10, 0\n-5,1.5\n";
  const auto r = readStartRegion(f, 2);
  ASSERT_EQ(r.points.size(), 2u);
  EXPECT_TRUE(r.fromFile);
  EXPECT_EQ(r.lower, Eigen::Vector2d(-5, 0));
  EXPECT_EQ(r.upper, Eigen::Vector2d(10, 1.5));
  std::ofstream(f) << "1,2\n3\n";
  try {
    readStartRegion(f, 2);
    FAIL();
  } catch (const pcmpc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("starts.csv:2: expected 2 numbers (one per state), got 1"), std::string::npos) << e.what();
  }
}

TEST(StartRegion, MistakesNameTheEntry) {
  auto message = [](const std::string& text) {
    try {
      readStartRegion(text, 2);
    } catch (const pcmpc::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"lower": [1], "upper": [2, 3]})").find("/lower: expected 2 entries (one per state), got 1"), std::string::npos);
  EXPECT_NE(message(R"({"lower": [1, 5], "upper": [2, 3]})").find("/lower/1: exceeds the upper bound"), std::string::npos);
  EXPECT_NE(message(R"({"lower": [1, 2]})").find("\"upper\" is missing"), std::string::npos);
  EXPECT_NE(message("/no/such/file.csv").find("neither a JSON box nor a readable CSV file"), std::string::npos);
}

TEST(Autodesign, CaseStudy1NearTheOriginNeedsOneLevel) {
  const Outcome o = designHierarchy(request("cs1", R"({"lower": [-20, -2], "upper": [100, 2]})"));
  EXPECT_EQ(o.levels, 1);
  EXPECT_EQ(o.hierarchy["controllers"]["designed"]["type"], "tmpc");
  for (const auto& c : o.checks) EXPECT_TRUE(c.holds) << c.what;
  expectStartsEverywhere(o, "designed");
}

TEST(Autodesign, CaseStudy1FromTheSegmentToThePapersStartNeedsTwoLevels) {
  const Outcome o = designHierarchy(request("cs1", R"({"lower": [1000, 0], "upper": [2700, 0]})"));
  EXPECT_EQ(o.levels, 2);
  expectStackRules(o, 30);
  expectStartsEverywhere(o, "designed");
  expectStartsEverywhere(o, "tmpc");
  // the baseline's horizon is the shortest: one step less fails from the farthest point (a QP solve)
  Json shorter = o.hierarchy;
  const int N = shorter["controllers"]["tmpc"]["horizon"];
  shorter["controllers"]["tmpc"]["horizon"] = N - 1;
  pcmpc::config::Setup s = pcmpc::config::loadSetup(shorter, "", {"tmpc"});
  auto& c = *s.controllers.front().controller;
  c.step(0, Eigen::Vector2d(2700, 0));
  EXPECT_GT(c.stats().front().infeasible, 0) << "horizon " << N - 1 << " should be infeasible at 2700";
  // the report: a reason for every choice, and the hand-over among its checks
  for (const auto& l : o.design)
    for (const auto& ch : l.choices) EXPECT_FALSE(ch.reason.empty()) << l.name << " " << ch.what;
  bool sawHandOver = false;
  for (const auto& ch : o.checks) sawHandOver = sawHandOver || ch.what.find("EP_stability") != std::string::npos;
  EXPECT_TRUE(sawHandOver);
  // every designed tube robustly invariant, checked by vertices instead of the design's LPs: for a
  // polytope E and a box W, A_K E (+) W subset E iff A_K v + w lies in E for every vertex v of E and
  // w of W (the set A_K E (+) W is the hull of those points); every level's guarantee certified
  pcmpc::config::Setup ds = pcmpc::config::loadSetup(o.hierarchy, "", {"designed"});
  const auto& stack = *ds.controllers.front().controller;
  for (int l = 0; l < stack.numLevels(); ++l) {
    const auto& sp = stack.level(l).spec();
    SCOPED_TRACE(sp.name);
    EXPECT_EQ(sp.tube.guarantee.state, pcmpc::tube::Guarantee::Certified) << sp.tube.guarantee.note;
    // the set the tube must reject: the designer's own (a Parent's W^P) if it has one, else the
    // system's W for the Child and {0} for a Parent (the gap to the model below is 0: one linear model)
    const Eigen::Index n = sp.A.rows();
    const pcmpc::sets::Polytope W = sp.tube.disturbance ? *sp.tube.disturbance
                                    : l == 0              ? ds.system.W
                                                          : pcmpc::sets::Polytope::point(Eigen::VectorXd::Zero(n));
    const Eigen::MatrixXd Wv = W.vertices(), Ev = sp.tube.polytope.vertices();
    const Eigen::MatrixXd AK = sp.A + sp.B * sp.K;
    for (Eigen::Index i = 0; i < Ev.cols(); ++i)
      for (Eigen::Index j = 0; j < Wv.cols(); ++j) {
        const Eigen::VectorXd p = AK * Ev.col(i) + Wv.col(j);
        EXPECT_LE(sp.tube.polytope.violation(p), 1e-7 * (1.0 + p.lpNorm<Eigen::Infinity>())) << "vertex " << i << ", w vertex " << j;
      }
  }
  ASSERT_EQ(o.timing.size(), 2u);
  EXPECT_GT(o.timing.front().steps, 0);
}

TEST(Autodesign, BeyondTheBiLevelReachNeedsThreeLevels) {
  if (pcmpcTestCount(10) < 10) GTEST_SKIP() << "a 13 s design (PCMPC_TEST_QUICK)";
  const Outcome o = designHierarchy(request("cs1-wide", R"({"lower": [20000, 0], "upper": [20000, 0]})"));
  EXPECT_EQ(o.levels, 3);
  expectStackRules(o, 30);
  expectStartsEverywhere(o, "designed");
}

TEST(Autodesign, TooFewLevelsSaysWhatWouldBeNeeded) {
  // two levels cannot reach 20000 with 30 decisions
  const std::string m = designError(request("cs1-wide", R"({"lower": [20000, 0], "upper": [20000, 0]})", 200.0, 2));
  EXPECT_MESSAGE(m, "do not reach every start point");
  EXPECT_MESSAGE(m, "--max-levels 3");
}

TEST(Autodesign, ABudgetNoDesignMeetsIsRefused) {
  EXPECT_MESSAGE(designError(request("cs1", R"({"lower": [2700, 0], "upper": [2700, 0]})", 1e-6)), "no design meets the budget of 1e-06 ms");
}

TEST(Autodesign, AStartPointOutsideTheStateBoundsIsRefused) {
  EXPECT_MESSAGE(designError(request("cs1", R"({"lower": [-100, 0], "upper": [0, 0]})")), "start point [-100, 0] lies outside the state bounds X");
}

TEST(Autodesign, WhereNoControllerCanStartItSaysSo) {
  // at x1 = 0 with velocity 9000 no input in [-5, 5] stops the mass before x1 = -50 (an LP without
  // tubes; found after the level search, 8 s: not under PCMPC_TEST_QUICK)
  if (pcmpcTestCount(10) == 10) {
    EXPECT_MESSAGE(designError(request("cs1", R"({"lower": [0, 9000], "upper": [0, 9000]})")), "no controller can start at [0, 9000]");
  }
  // at the bound x1 = -50 at rest: reachable without tubes, not with the Child's tube of 19.7
  EXPECT_MESSAGE(designError(request("cs1", R"({"lower": [-50, 0], "upper": [-50, 0]})")), "no tube MPC can start at [-50, 0]");
}

TEST(Autodesign, NonlinearCaseStudy2WithTheCompensatedChild) {
  const Outcome o = designHierarchy(request("cs2-nonlinear", R"({"lower": [3.9, 3.9], "upper": [4.1887902047863905, 4.1887902047863905]})"));
  EXPECT_EQ(o.levels, 1);
  EXPECT_EQ(o.hierarchy["controllers"]["designed"]["ancillary"]["compensate"], true);
  expectStartsEverywhere(o, "designed");
}

TEST(Autodesign, MonteCarloStartsAreUniformInTheRegion) {
  pcmpc::config::Simulation sim;
  sim.x0 = Eigen::Vector2d(9, 9);
  EXPECT_EQ(pcmpc::campaign::runStart(sim, 3, 5), sim.x0);
  sim.x0Region = std::make_pair(Eigen::VectorXd(Eigen::Vector2d(1000, -1)), Eigen::VectorXd(Eigen::Vector2d(2700, 1)));
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd x = pcmpc::campaign::runStart(sim, 3, i);
    ASSERT_GE(x(0), 1000);
    ASSERT_LE(x(0), 2700);
    ASSERT_GE(x(1), -1);
    ASSERT_LE(x(1), 1);
    mean += x / n;
  }
  EXPECT_NEAR(mean(0), 1850, 40);  // 4 standard errors of the mean (1700 / sqrt(12 n) = 11)
  EXPECT_NEAR(mean(1), 0, 0.06);
  EXPECT_EQ(pcmpc::campaign::runStart(sim, 3, 17), pcmpc::campaign::runStart(sim, 3, 17));
  EXPECT_NE(pcmpc::campaign::runStart(sim, 3, 17), pcmpc::campaign::runStart(sim, 4, 17));
}

}  // namespace
