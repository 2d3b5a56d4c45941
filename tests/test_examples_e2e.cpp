// End to end: the real pcmpc command on the real example files (Monte Carlo campaigns of the
// same files: test_montecarlo).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "config/hierarchy.hpp"
#include "sim/closed_loop.hpp"
#include "cli_helpers.hpp"

using namespace pcmpc;
using json::Json;
namespace fs = std::filesystem;

namespace {
using e2e::Cli;
using e2e::example;
using e2e::runCli;

fs::path tmp(const std::string& name) { return e2e::scratch(name); }

Json summary(const fs::path& dir, const std::string& controller) {
  return json::readFile((dir / controller / "summary.json").string());
}

// trajectory.csv as columns by name (numbers; the phase column as NaN)
std::map<std::string, std::vector<double>> trajectory(const fs::path& dir, const std::string& controller) {
  std::ifstream in(dir / controller / "trajectory.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream hs(line);
  for (std::string cell; std::getline(hs, cell, ',');) names.push_back(cell);
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    size_t i = 0;
    for (std::string cell; std::getline(ls, cell, ',') && i < names.size(); ++i)
      cols[names[i]].push_back(std::strtod(cell.c_str(), nullptr));
  }
  return cols;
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
  // the controllable-distance ratio along x1 at zero velocity: the stack reaches farther than the
  // TMPC (the paper's headline; its "above 3" is not met with these horizons, 2.78: docs/results.md).
  // Each reach itself is checked against bisection on its level's own QP in test_reach.
  const Json sets = json::readFile((out / "sets.json").string());
  const double dPc = sets["controllers"]["parent-child"]["ray_distance"]["distance"];
  const double dTm = sets["controllers"]["tmpc"]["ray_distance"]["distance"];
  EXPECT_GT(dPc / dTm, 1.0);
  // the paper's tightened bounds (-40.77, 9996.41, 2.86) within 2 %
  const Json& lv = sets["controllers"]["tmpc"]["levels"][0];
  EXPECT_NEAR(lv["tightened_state_box"]["lower"][0].get<double>(), -40.77, 0.02 * 40.77);
  EXPECT_NEAR(lv["tightened_state_box"]["upper"][1].get<double>(), 9996.41, 0.02 * 9996.41);
  EXPECT_NEAR(lv["tightened_input_box"]["upper"][0].get<double>(), 2.86, 0.02 * 2.86);
  const Json& par = sets["controllers"]["parent-child"]["levels"][0];
  EXPECT_NEAR(par["tightened_state_box"]["lower"][0].get<double>(), 36.0, 0.02 * 36);
  EXPECT_NEAR(par["tightened_state_box"]["upper"][1].get<double>(), 9984.86, 0.02 * 9984.86);
  EXPECT_NEAR(par["tightened_input_box"]["upper"][0].get<double>(), 2.0, 0.05 * 2);
  // paper eq. (EP_stability) against the controller that takes over, the secondary (horizon 10):
  // an independent ray-shooting computation with pcmpc's sets (issue 13) finds 16 of the 22
  // vertices of r (+) E^P steerable in 10 steps; horizon 11 steers all of them.
  const Json& ep = par["ep_stability"];
  EXPECT_FALSE(ep["shown"].get<bool>());
  EXPECT_EQ(ep["checked_against"].get<std::string>(), "parent-child/secondary");
  EXPECT_EQ(ep["horizon"].get<int>(), 10);
  EXPECT_EQ(ep["vertices_checked"].get<int>(), 22);
  EXPECT_EQ(ep["vertices_steerable"].get<int>(), 16);
  EXPECT_NE(r.out.find("16 of 22 vertices"), std::string::npos) << "the start-up warning names the count";
}

TEST(ExamplesE2E, CaseStudy1HandOverCheckPassesWithSecondaryHorizonEleven) {
  Json cfg = json::readFile(example("cs1-linear.json"));
  cfg["controllers"] = {{"parent-child", cfg["controllers"]["parent-child"]}};
  cfg["controllers"]["parent-child"]["secondary"]["horizon"] = 11;
  const fs::path dir = tmp("cs1-h11");
  std::ofstream(dir / "h11.json") << cfg.dump(2);
  const Cli r = runCli("sets " + (dir / "h11.json").string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json sets = json::readFile((dir / "out" / "sets.json").string());
  const Json& ep = sets["controllers"]["parent-child"]["levels"][0]["ep_stability"];
  EXPECT_TRUE(ep["shown"].get<bool>()) << ep.dump();
  EXPECT_EQ(ep["vertices_steerable"].get<int>(), 22);
  EXPECT_EQ(r.out.find("EP_stability"), std::string::npos) << "no warning once the check holds";
}

TEST(ExamplesE2E, ThreeLevelReachesWhereTheBiLevelStackCannotStart) {
  const fs::path out = tmp("three");
  const Cli r = runCli("sets " + example("three-level.json") + " -o " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json sets = json::readFile((out / "sets.json").string());
  EXPECT_FALSE(sets["controllers"]["parent-child"]["ray_distance"]["x0_feasible"].get<bool>());
  EXPECT_TRUE(sets["controllers"]["three-level"]["ray_distance"]["x0_feasible"].get<bool>());
}

TEST(ExamplesE2E, CaseStudy2NonlinearChildThroughTheCli) {
  const fs::path out = tmp("cs2");
  const Cli r = runCli("run " + example("cs2-nonlinear.json") + " -o " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json pc = summary(out, "parent-child"), orig = summary(out, "tmpc-original"), ext = summary(out, "tmpc-extended");
  // the original TMPC is infeasible from x0: a reported infeasible solve, not a crash
  EXPECT_GE(orig["infeasible_solves"].get<int>(), 1);
  EXPECT_EQ(ext["infeasible_solves"].get<int>(), 0);
  // the compensated Child (and tmpc-robust) keep their tubes; the paper's box tube does not
  EXPECT_EQ(pc["tube_violations"]["parent-child/child"].get<int>(), 0);
  EXPECT_EQ(pc["tube_violations"]["parent-child/secondary"].get<int>(), 0);
  // The Parent's model-error bound |w^P_2| <= 0.4 holds only for |x1| <= 2.37 (../shared/DESIGN.md
  // section 4; the run starts at x1 = 4 pi / 3): there the Child's corridor problems may fail and the
  // Theorem 2 warm start applied instead leaves the Parent's tube (Theorem 1 is counted over every
  // step of every applied plan). Such exits occur, and only at states with |x1| > 2.37.
  const auto tr = trajectory(out, "parent-child");
  const auto& exits = tr.at("viol_tube[parent-child/parent 1]");
  const auto& x1 = tr.at("x1");
  int counted = 0;
  for (size_t k = 0; k < exits.size(); ++k)
    if (exits[k] > 1e-6) {
      ++counted;
      EXPECT_GT(std::abs(x1[k]), 2.37) << "a Parent-tube exit at k=" << k << " where the model-error bound holds";
    }
  EXPECT_EQ(counted, pc["tube_violations"]["parent-child/parent 1"].get<int>());
  EXPECT_GT(counted, 0) << "the known inconsistency of the paper's W^P shows near x0";
  EXPECT_GT(pc["max_tube_violation"]["parent-child/parent 1"].get<double>(), 0.68) << "beyond the tube's own half width";
  const Json robust = summary(out, "tmpc-robust");
  EXPECT_EQ(robust["tube_violations"]["tmpc-robust"].get<int>(), 0);
  EXPECT_GT(ext["tube_violations"]["tmpc-extended"].get<int>(), 0);
  for (const Json* j : {&pc, &ext, &robust}) {
    EXPECT_TRUE((*j)["converged"].get<bool>()) << (*j)["controller"];
    EXPECT_EQ((*j)["max_constraint_violation"].get<double>(), 0.0) << (*j)["controller"];
  }
  // The Parent's nominal input bound V^C (-) K^P E^P as sets.json reports it. With the paper's Child
  // (|v| <= 0.25): 0.25 - 0.0345 = 0.2155 (../shared/DESIGN.md section 4; the paper prints 0.22).
  // With the robust Child, V^C is the compensated law's input set, and the bound is V^C - 0.0345.
  const Cli sr = runCli("sets " + example("cs2-nonlinear.json") + " -o " + (out / "sets").string());
  ASSERT_EQ(sr.rc, 0) << sr.out;
  const Json sets = json::readFile((out / "sets" / "sets.json").string());
  const Json& paperLevels = sets["controllers"]["parent-child-paper"]["levels"];
  EXPECT_NEAR(paperLevels[0]["tightened_input_box"]["upper"][0].get<double>(), 0.2155, 1e-3);
  EXPECT_NEAR(paperLevels[0]["tightened_input_box"]["upper"][0].get<double>(), 0.22, 0.005);
  const Json& robustLevels = sets["controllers"]["parent-child"]["levels"];
  const double vChild = robustLevels[1]["tightened_input_box"]["upper"][0].get<double>();
  EXPECT_LT(vChild, 0.25);
  EXPECT_NEAR(robustLevels[0]["tightened_input_box"]["upper"][0].get<double>(), vChild - 0.0345, 1e-3);
  // the paper's own design, in the same table: its box tubes are left (|e| <= 0.04 < |w| <= 0.1)
  const Json paper = summary(out, "parent-child-paper");
  EXPECT_GT(paper["tube_violations"]["parent-child-paper/child"].get<int>(), 0);
  EXPECT_FALSE(paper["levels_without_tube_guarantee"].empty());
  EXPECT_EQ(paper["constraint_violation_steps"].get<int>(), 0);
  // the paper: the costs are comparable; an independent implementation of the paper's design
  // (examples/data/README.md) is 1.05 % above its TMPC with a disturbance and 0.85 % without.
  // Within 2 %: the stacks' first corridor problems, infeasible near x0, take the smallest
  // feasible inflation (the warm start instead costs 7-9 %: docs/results.md)
  const double ratio = pc["total_cost"].get<double>() / ext["total_cost"].get<double>();
  EXPECT_LT(std::abs(ratio - 1.0), 0.02) << pc["total_cost"] << " vs " << ext["total_cost"];
  const double paperRatio = paper["total_cost"].get<double>() / ext["total_cost"].get<double>();
  EXPECT_LT(std::abs(paperRatio - 1.0), 0.02) << paper["total_cost"];
}

TEST(ExamplesE2E, CaseStudy2WithTheIpoptChild) {
  // the same file with the Child switched to Ipopt by one key, run through the CLI
  Json cfg = json::readFile(example("cs2-nonlinear.json"));
  cfg["controllers"] = {{"parent-child", cfg["controllers"]["parent-child"]}};
  cfg["controllers"]["parent-child"]["levels"][1]["solver"] = {{"plugin", "ipopt"}};
  const fs::path dir = tmp("cs2-ipopt");
  std::ofstream(dir / "cs2-ipopt.json") << cfg.dump(2);
  const Cli r = runCli("run " + (dir / "cs2-ipopt.json").string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json pc = summary(dir / "out", "parent-child");
  EXPECT_TRUE(pc["converged"].get<bool>());
  EXPECT_EQ(pc["max_constraint_violation"].get<double>(), 0.0);
  // the first corridor problems are infeasible (Theorem 2's premise fails near x0): solved with the
  // smallest feasible inflation of the corridor, not the warm start
  EXPECT_GE(pc["inflated_solves_per_level"]["parent-child/child"].get<int>(), 1);
  EXPECT_EQ(pc["fallbacks"].get<int>(), 0);
}

TEST(ExamplesE2E, InterruptKeepsTheStepsDoneAndMarksTheSummaryIncomplete) {
  Json cfg = json::readFile(example("three-level.json"));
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
  const Json j = json::readFile((first / "summary.json").string());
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
  // each option with its type, bounds and default (the declarations, as in docs/plugin-options.md)
  EXPECT_NE(p.out.find("integer >= 1"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("number > 0"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("(required)"), std::string::npos) << p.out;
  const fs::path bad = tmp("bad") / "bad.json";
  std::ofstream(bad) << R"({"system": {}})";
  const Cli b = runCli("validate " + bad.string());
  EXPECT_EQ(b.rc, 1);
  EXPECT_NE(b.out.find("bad.json: /cost: required key is missing"), std::string::npos) << b.out;
}

// The examples beyond the paper (3, 4 and 6 states; one and two inputs): every level's tube has an
// LP certificate, the hand-over checks hold, and the stack keeps every constraint and every tube
// on the run's disturbances. Their 200-run campaigns are in docs/results.md.
TEST(ExamplesE2E, ExamplesBeyondThePaperRunWithCertifiedTubes) {
  struct Case {
    const char* file;
    const char* stack;
    int states, inputs, levels;
  };
  for (const Case& c : {Case{"triple-integrator.json", "three-level", 3, 1, 3}, Case{"point-mass-2d.json", "parent-child", 4, 2, 2},
                        Case{"quadrotor-planar.json", "parent-child", 6, 2, 2}}) {
    SCOPED_TRACE(c.file);
    const fs::path out = tmp(std::string("any-") + c.file);
    const Cli r = runCli("run " + example(c.file) + " -o " + out.string() + " --no-progress");
    ASSERT_EQ(r.rc, 0) << r.out;
    EXPECT_EQ(r.out.find("guarantees do not hold"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("EP_stability"), std::string::npos) << r.out;
    const Json sets = json::readFile((out / "sets.json").string());
    const Json& levels = sets["controllers"][c.stack]["levels"];
    ASSERT_EQ(levels.size(), static_cast<size_t>(c.levels));
    for (const auto& lv : levels) {
      EXPECT_EQ(lv["tube"]["certificate"]["guarantee"], "certified") << lv["name"];
      EXPECT_EQ(lv["tube"]["certificate"]["failing_facets"].get<int>(), 0) << lv["name"];
      EXPECT_EQ(lv["tube_box"]["lower"].size(), static_cast<size_t>(c.states));
      if (lv.contains("ep_stability")) {
        EXPECT_TRUE(lv["ep_stability"]["shown"].get<bool>()) << lv["ep_stability"].dump();
      }
    }
    for (const std::string& name : {std::string(c.stack), std::string("tmpc")}) {
      const Json s = summary(out, name);
      EXPECT_TRUE(s["converged"].get<bool>()) << name;
      EXPECT_EQ(s["constraint_violation_steps"].get<int>(), 0) << name;
      EXPECT_EQ(s["input_saturations"].get<int>(), 0) << name;
      for (const auto& [level, n] : s["tube_violations"].items()) EXPECT_EQ(n.get<int>(), 0) << level;
      EXPECT_TRUE(s["levels_without_tube_guarantee"].empty()) << name;
      EXPECT_TRUE(s["levels_with_sampled_tube_guarantee"].empty()) << name;
      EXPECT_EQ(s["final_state"].size(), static_cast<size_t>(c.states));
    }
    // the stack reached the end of its primary phase (every Parent dropped, the secondary took over)
    EXPECT_FALSE(summary(out, c.stack)["phase_switch_steps"].empty());
  }
}

// The continuous-time cart-pole (plant: CVODES) under a bi-level stack whose tubes are designed
// for the nonlinear error dynamics (tube "model_error"): certified at every level, no violation,
// no tube exit. Without the model-error bound the Child's certificate covers only the
// linearisation, and the command says so.
TEST(ExamplesE2E, ContinuousCartPoleUnderABiLevelStackWithModelErrorTubes) {
  const fs::path out = tmp("cart-pole");
  const Cli r = runCli("run " + example("cart-pole.json") + " -o " + out.string() + " --no-progress");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(r.out.find("guarantees do not hold"), std::string::npos) << r.out;
  const Json sets = json::readFile((out / "sets.json").string());
  for (const std::string c : {"parent-child", "tmpc"})
    for (const auto& lv : sets["controllers"][c]["levels"]) {
      SCOPED_TRACE(lv["name"].get<std::string>());
      // the model-error box is a sampled maximum: the guarantee is 'sampled', and says so
      EXPECT_EQ(lv["tube"]["certificate"]["guarantee"], "sampled");
      EXPECT_NE(lv["tube"]["certificate"]["sampled"].get<std::string>().find("sampled maximum"), std::string::npos);
      ASSERT_TRUE(lv["tube"].contains("model_error"));
      EXPECT_GE(lv["tube"]["model_error"]["designs"].get<int>(), 2);  // the bound depends on E: a fixed point
      for (const auto& h : lv["tube"]["model_error"]["half_widths"]) EXPECT_GT(h.get<double>(), 0.0);
    }
  for (const std::string c : {"parent-child", "tmpc"}) {
    SCOPED_TRACE(c);
    const Json s = summary(out, c);
    EXPECT_TRUE(s["converged"].get<bool>());
    EXPECT_EQ(s["constraint_violation_steps"].get<int>(), 0);
    EXPECT_EQ(s["fallbacks"].get<int>(), 0);
    for (const auto& [level, n] : s["tube_violations"].items()) EXPECT_EQ(n.get<int>(), 0) << level;
    EXPECT_TRUE(s["levels_without_tube_guarantee"].empty());
  }
  EXPECT_FALSE(summary(out, "parent-child")["phase_switch_steps"].empty());

  // the same Child tube without its model-error bound: no guarantee, and a warning that says why
  Json cfg = json::readFile(example("cart-pole.json"));
  cfg["controllers"]["parent-child"]["levels"][1]["tube"].erase("model_error");
  cfg["controllers"].erase("tmpc");
  const fs::path file = tmp("cart-pole-no-model-error") / "h.json";
  std::ofstream(file) << cfg.dump(2);
  const Cli v = runCli("validate " + file.string());
  ASSERT_EQ(v.rc, 0) << v.out;
  EXPECT_NE(v.out.find("holds for the linearisation at the target only"), std::string::npos) << v.out;
}

// Every linear level of the examples on the dense solver and on sparse-ipm: the same closed loops
// (costs to 1e-6, every count equal). Writes both variants of each file and runs the command.
TEST(ExamplesE2E, SparseAndDenseQpSolversGiveTheSameClosedLoops) {
  std::vector<std::string> names = {"cs1-linear", "three-level", "triple-integrator", "point-mass-2d", "quadrotor-planar"};
  if (pcmpcTestCount(10) < 10) names.resize(2);  // the sanitizer run: the two paper-scale linear examples
  for (const std::string& name : names) {
    Json base = json::readFile(example(name + ".json"));
    std::map<std::string, fs::path> outs;
    for (const std::string plugin : {"dense-active-set", "sparse-ipm"}) {
      Json j = base;
      int linearLevels = 0;
      auto set = [&](Json& level) {
        const bool nonlinear = level.contains("model") || (level.contains("solver") && level["solver"].value("plugin", "") == "ipopt") ||
                               (level.contains("solver") && level["solver"].value("plugin", "") == "sqp");
        if (nonlinear) return;
        level["solver"] = Json{{"plugin", plugin}};
        // an infeasible problem (three-level's parent-child starts outside its region) on the
        // warm start: the inflation search would turn the solvers' 1e-9 differences at a
        // degenerate minimal inflation into different plans; the paper's problems are compared
        level["on_infeasible"] = "warm-start";
        ++linearLevels;
      };
      for (auto& [cname, c] : j["controllers"].items()) {
        if (c.value("type", "") == "stack") {
          for (auto& l : c["levels"]) set(l);
          if (c.contains("secondary")) set(c["secondary"]);
        } else {
          set(c);
        }
      }
      ASSERT_GT(linearLevels, 0) << name;
      const fs::path dir = tmp("solvers-" + name + "-" + plugin);
      fs::create_directories(dir);
      const fs::path file = dir / (name + ".json");
      std::ofstream(file) << j.dump(1);
      const Cli r = runCli("run " + file.string() + " -o " + (dir / "out").string());
      ASSERT_EQ(r.rc, 0) << name << " " << plugin << "\n" << r.out;
      outs[plugin] = dir / "out";
    }
    for (auto& [cname, c] : base["controllers"].items()) {
      const Json a = summary(outs["dense-active-set"], cname), b = summary(outs["sparse-ipm"], cname);
      const double ca = a.at("total_cost").get<double>(), cb = b.at("total_cost").get<double>();
      EXPECT_LT(std::abs(ca - cb) / std::abs(ca), 1e-6) << name << " " << cname << ": " << ca << " vs " << cb;
      int counts = 0;
      for (auto& [key, value] : a.items())
        if (value.is_number_integer()) {
          EXPECT_EQ(value, b.at(key)) << name << " " << cname << " " << key;
          ++counts;
        }
      EXPECT_GT(counts, 5) << name << " " << cname;
      // round-off apart (the counts above use the documented tolerance)
      EXPECT_NEAR(a.at("max_constraint_violation").get<double>(), b.at("max_constraint_violation").get<double>(), 1e-9)
          << name << " " << cname;
    }
  }
}

TEST(ExamplesE2E, AutoTakesTheDenseSolverUpTo250CondensedVariablesAndTheStageSolverAbove) {
  // the point mass's TMPC (4 states, 2 inputs): 4 + 2 N condensed variables; N = 123 gives 250,
  // N = 124 gives 252 (hierarchy::kSparseAboveVariables, measured in docs/results.md)
  for (const int horizon : {123, 124}) {
    Json j = json::readFile(example("point-mass-2d.json"));
    Json t = j["controllers"]["tmpc"];
    t["horizon"] = horizon;
    j["controllers"] = Json{{"tmpc", t}};
    j["simulation"]["steps"] = 3;
    const fs::path dir = tmp("auto-" + std::to_string(horizon));
    fs::create_directories(dir);
    const fs::path file = dir / "point-mass.json";
    std::ofstream(file) << j.dump(1);
    const Cli r = runCli("run " + file.string() + " -v -o " + (dir / "out").string());
    ASSERT_EQ(r.rc, 0) << r.out;
    if (horizon == 123)
      EXPECT_TRUE(e2e::contains(r.out, "tmpc: k=1 QP 250 variables (dense-active-set)")) << r.out;
    else
      EXPECT_TRUE(e2e::contains(r.out, "tmpc: k=1 stage QP, 125 stages (sparse-ipm)")) << r.out;
  }
}

TEST(ExamplesE2E, TheEmbeddingExampleRunsCaseStudy1InItsOwnLoop) {
  // examples/embed/embed_stack.cpp: the C++ API of one step (measure, step, apply) in a user's loop
  const e2e::Cli r = e2e::runCommand(std::string(PCMPC_EMBED_EXAMPLE) + " " + e2e::example("cs1-linear.json") + " parent-child 2>&1");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(e2e::contains(r.out, "60 steps: largest distance outside X 0, outside U 0; tube exits 0, fallbacks 0")) << r.out;
  EXPECT_TRUE(e2e::contains(r.out, "phase P1")) << r.out;
  const e2e::Cli bad = e2e::runCommand(std::string(PCMPC_EMBED_EXAMPLE) + " " + e2e::example("cs1-linear.json") + " no-such 2>&1");
  EXPECT_EQ(bad.rc, 1) << bad.out;
  EXPECT_TRUE(e2e::contains(bad.out, "no-such")) << bad.out;
}
