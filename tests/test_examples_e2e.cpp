// End to end: the real pcmpc command on the real example files (Monte Carlo campaigns of the
// same files: test_montecarlo).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "config/hierarchy.hpp"
#include "sim/closed_loop.hpp"
#include "cli_helpers.hpp"

using namespace pcmpc;
using config::Json;
namespace fs = std::filesystem;

namespace {
using e2e::Cli;
using e2e::example;
using e2e::runCli;

fs::path tmp(const std::string& name) { return e2e::scratch(name); }

Json summary(const fs::path& dir, const std::string& controller) {
  return config::readFile((dir / controller / "summary.json").string());
}

}  // namespace

TEST(ExamplesE2E, CaseStudy1ThroughTheCli) {
  const fs::path out = tmp("cs1");
  const Cli r = runCli("run " + example("cs1-linear.json") + " -o " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("parent-child"), std::string::npos);
  EXPECT_NE(r.out.find("total_cost"), std::string::npos);
  for (const std::string c : {"tmpc", "parent-child"}) {
    ASSERT_TRUE(fs::exists(out / c / "trajectory.csv")) << c;
    const Json j = summary(out, c);
    for (const char* key : {"controller", "steps", "total_cost", "converged", "max_constraint_violation", "tube_violations",
                            "infeasible_solves", "fallbacks", "phase_switch_steps", "solve_time_ms"})
      EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["steps"], 60);
    EXPECT_TRUE(j["complete"].get<bool>());
    EXPECT_TRUE(j["converged"].get<bool>()) << c;
    EXPECT_EQ(j["max_constraint_violation"].get<double>(), 0.0) << c;
    EXPECT_EQ(j["infeasible_solves"].get<int>(), 0) << c;
    for (auto& [level, n] : j["tube_violations"].items()) EXPECT_EQ(n.get<int>(), 0) << level;
    EXPECT_TRUE(j["solve_time_ms"]["per_iteration"].contains("p95"));
  }
  const Json pc = summary(out, "parent-child"), tm = summary(out, "tmpc");
  ASSERT_EQ(pc["phase_switch_steps"].size(), 1u);  // the Parent becomes inactive once
  // docs/results.md: TMPC is cheaper, by less than 10 % (paper: 3 %)
  const double ratio = pc["total_cost"].get<double>() / tm["total_cost"].get<double>();
  EXPECT_GT(ratio, 1.0);
  EXPECT_LT(ratio, 1.10);
  // the controllable-distance ratio along x1 at zero velocity (paper: above 3; ours: docs/results.md)
  const Json sets = config::readFile((out / "sets.json").string());
  const double dPc = sets["controllers"]["parent-child"]["ray_distance"]["distance"];
  const double dTm = sets["controllers"]["tmpc"]["ray_distance"]["distance"];
  EXPECT_GT(dPc / dTm, 2.7);
  // the paper's tightened bounds (-40.77, 9996.41, 2.86) within 2 %
  const Json& lv = sets["controllers"]["tmpc"]["levels"][0];
  EXPECT_NEAR(lv["tightened_state_box"]["lower"][0].get<double>(), -40.77, 0.02 * 40.77);
  EXPECT_NEAR(lv["tightened_state_box"]["upper"][1].get<double>(), 9996.41, 0.02 * 9996.41);
  EXPECT_NEAR(lv["tightened_input_box"]["upper"][0].get<double>(), 2.86, 0.02 * 2.86);
  const Json& par = sets["controllers"]["parent-child"]["levels"][0];
  EXPECT_NEAR(par["tightened_state_box"]["lower"][0].get<double>(), 36.0, 0.02 * 36);
  EXPECT_NEAR(par["tightened_state_box"]["upper"][1].get<double>(), 9984.86, 0.02 * 9984.86);
  EXPECT_NEAR(par["tightened_input_box"]["upper"][0].get<double>(), 2.0, 0.05 * 2);
  EXPECT_TRUE(par["ep_stability"]["shown"].get<bool>());
}

TEST(ExamplesE2E, ThreeLevelReachesWhereTheBiLevelStackCannotStart) {
  const fs::path out = tmp("three");
  const Cli r = runCli("sets " + example("three-level.json") + " -o " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json sets = config::readFile((out / "sets.json").string());
  EXPECT_FALSE(sets["controllers"]["parent-child"]["ray_distance"]["x0_feasible"].get<bool>());
  EXPECT_TRUE(sets["controllers"]["three-level"]["ray_distance"]["x0_feasible"].get<bool>());
}

TEST(ExamplesE2E, CaseStudy2NonlinearChildWithIpopt) {
  const fs::path out = tmp("cs2");
  const Cli r = runCli("run " + example("cs2-nonlinear.json") + " -o " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json pc = summary(out, "parent-child"), orig = summary(out, "tmpc-original"), ext = summary(out, "tmpc-extended");
  // the original TMPC is infeasible from x0: a reported infeasible solve, not a crash
  EXPECT_GE(orig["infeasible_solves"].get<int>(), 1);
  EXPECT_EQ(ext["infeasible_solves"].get<int>(), 0);
  // the Parent's model-error bound does not hold near x0: the Child's first solves may fail,
  // the fallback is applied and counted, and the run still converges without violations
  EXPECT_EQ(pc["fallbacks"].get<int>(), pc["fallbacks_per_level"]["parent-child/child"].get<int>() +
                                            pc["fallbacks_per_level"]["parent-child/parent 1"].get<int>() +
                                            pc["fallbacks_per_level"]["parent-child/secondary"].get<int>());
  // the compensated Child (and tmpc-robust) keep their tubes; the paper's box tube does not
  for (auto& [level, n] : pc["tube_violations"].items()) EXPECT_EQ(n.get<int>(), 0) << level;
  const Json robust = summary(out, "tmpc-robust");
  EXPECT_EQ(robust["tube_violations"]["tmpc-robust"].get<int>(), 0);
  EXPECT_GT(ext["tube_violations"]["tmpc-extended"].get<int>(), 0);
  for (const Json* j : {&pc, &ext, &robust}) {
    EXPECT_TRUE((*j)["converged"].get<bool>()) << (*j)["controller"];
    EXPECT_EQ((*j)["max_constraint_violation"].get<double>(), 0.0) << (*j)["controller"];
  }
  // docs/results.md: the costs are comparable (within 20 %)
  const double ratio = pc["total_cost"].get<double>() / ext["total_cost"].get<double>();
  EXPECT_LT(std::abs(ratio - 1.0), 0.2);
}

TEST(ExamplesE2E, CaseStudy2WithTheIpoptChild) {
  // the same file with the Child switched to Ipopt by one key, run through the CLI
  Json cfg = config::readFile(example("cs2-nonlinear.json"));
  cfg["controllers"] = {{"parent-child", cfg["controllers"]["parent-child"]}};
  cfg["controllers"]["parent-child"]["levels"][1]["solver"] = {{"plugin", "ipopt"}};
  const fs::path dir = tmp("cs2-ipopt");
  std::ofstream(dir / "cs2-ipopt.json") << cfg.dump(2);
  const Cli r = runCli("run " + (dir / "cs2-ipopt.json").string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json pc = summary(dir / "out", "parent-child");
  EXPECT_TRUE(pc["converged"].get<bool>());
  EXPECT_EQ(pc["max_constraint_violation"].get<double>(), 0.0);
  EXPECT_GE(pc["fallbacks_per_level"]["parent-child/child"].get<int>(), 1);  // the first corridor problems
}

TEST(ExamplesE2E, InterruptKeepsTheStepsDoneAndMarksTheSummaryIncomplete) {
  Json cfg = config::readFile(example("three-level.json"));
  cfg["simulation"]["steps"] = 1000000;  // cannot finish before the signal
  const fs::path dir = tmp("sigint");
  std::ofstream(dir / "long.json") << cfg.dump(2);
  // the disturbance file is written just before the first controller starts
  const int rc = e2e::runCliAndSignal("run " + (dir / "long.json").string() + " -o " + (dir / "out").string() + " --no-progress",
                                      "INT", (dir / "out" / "disturbance.csv").string(), 1.0, (dir / "log").string());
  EXPECT_EQ(rc, 130);
  const fs::path first = dir / "out" / "parent-child";
  ASSERT_TRUE(fs::exists(first / "summary.json"));
  EXPECT_TRUE(fs::exists(first / "trajectory.csv"));
  const Json j = config::readFile((first / "summary.json").string());
  EXPECT_FALSE(j["complete"].get<bool>());
  EXPECT_LT(j["steps"].get<int>(), 1000000);
}

TEST(ExamplesE2E, ValidateAndPluginsCommands) {
  const Cli v = runCli("validate " + example("cs1-linear.json"));
  EXPECT_EQ(v.rc, 0) << v.out;
  EXPECT_NE(v.out.find("valid"), std::string::npos);
  const Cli p = runCli("plugins");
  EXPECT_EQ(p.rc, 0);
  for (const char* name : {"dense-active-set", "ipopt", "sqp", "linear", "double-integrator", "cs2-sine", "cart-pole", "mrpi-outer",
                           "max-invariant", "box"})
    EXPECT_NE(p.out.find(name), std::string::npos) << name;
  const fs::path bad = tmp("bad") / "bad.json";
  std::ofstream(bad) << R"({"system": {}})";
  const Cli b = runCli("validate " + bad.string());
  EXPECT_EQ(b.rc, 1);
  EXPECT_NE(b.out.find("bad.json: /cost: required key is missing"), std::string::npos) << b.out;
}
