// Faults through the real CLI: each ends in its specific error (results kept) or in a logged,
// counted fallback. Model faults come from the test plugin "faulty" (tests/plugins/faulty_model.cpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "cli_helpers.hpp"
#include "json/json.hpp"

using namespace pcmpc;
using json::Json;
using e2e::contains;
using e2e::runCli;
namespace fs = std::filesystem;

namespace {

// Case study 2's extended TMPC (a nonlinear, NLP-solved level) on the faulty model, 12 steps.
Json faultyCs2(const std::string& fault, const std::string& in, long after) {
  Json cfg = json::readFile(e2e::example("cs2-nonlinear.json"));
  cfg["controllers"] = {{"tmpc-extended", cfg["controllers"]["tmpc-extended"]}};
  cfg["plugin_paths"] = {PCMPC_FAULT_PLUGIN_DIR};
  cfg["system"]["model"] = {{"plugin", "faulty"}, {"options", {{"fault", fault}, {"in", in}, {"after_calls", after}}}};
  cfg["simulation"]["steps"] = 12;
  return cfg;
}

Json summaryOf(const fs::path& out, const std::string& controller) {
  return json::readFile((out / controller / "summary.json").string());
}

struct Outcome {
  e2e::Cli cli;
  fs::path out;
};

Outcome run(const std::string& name, const Json& cfg, const std::string& extra = "") {
  const fs::path dir = e2e::scratch(name);
  const std::string file = e2e::writeConfig(dir, cfg);
  return {runCli("run " + file + " -o " + (dir / "out").string() + " --no-progress --allow-file-plugin-paths " + extra), dir / "out"};
}

}  // namespace

TEST(Faults, ModelPluginThrowingInThePlantEndsTheRunWithItsMessageAndKeepsTheSteps) {
  const Outcome o = run("throw-calc", faultyCs2("throw", "calc", 300));
  EXPECT_EQ(o.cli.rc, 1) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "model plugin 'faulty' (/system/model): calc threw 'simulated failure inside the plugin' at x = ["))
      << o.cli.out;
  const Json s = summaryOf(o.out, "tmpc-extended");
  EXPECT_FALSE(s["complete"].get<bool>());
  EXPECT_TRUE(contains(s["error"].get<std::string>(), "simulated failure"));
  EXPECT_GT(s["steps"].get<int>(), 0);  // the steps before the fault are kept
  EXPECT_LT(s["steps"].get<int>(), 12);
  EXPECT_TRUE(fs::exists(o.out / "tmpc-extended" / "trajectory.csv"));
}

TEST(Faults, ModelPluginReturningTheWrongSizeIsAShapeErrorNamingBothSizes) {
  const Outcome o = run("wrong-size", faultyCs2("wrong-size", "calc", 300));
  EXPECT_EQ(o.cli.rc, 1) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "model plugin 'faulty' (/system/model): returned f(x, u) with 3 entries, expected nx = 2"))
      << o.cli.out;
  EXPECT_FALSE(summaryOf(o.out, "tmpc-extended")["complete"].get<bool>());
}

TEST(Faults, ModelPluginReturningNanInTheSolveFallsBackToTheWarmStart) {
  const Outcome o = run("nan-diff", faultyCs2("nan", "calcDiff", 10));
  EXPECT_EQ(o.cli.rc, 0) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "model fault during the solve")) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "returned a non-finite f(x, u)")) << o.cli.out;
  const Json s = summaryOf(o.out, "tmpc-extended");
  EXPECT_TRUE(s["complete"].get<bool>());
  EXPECT_EQ(s["fallbacks"].get<int>(), 12);  // every solve needed the faulty Jacobians
}

TEST(Faults, ModelPluginThrowingInTheSolveFallsBackToTheWarmStart) {
  const Outcome o = run("throw-diff", faultyCs2("throw", "calcDiff", 10));
  EXPECT_EQ(o.cli.rc, 0) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "calcDiff threw 'simulated failure inside the plugin'")) << o.cli.out;
  EXPECT_EQ(summaryOf(o.out, "tmpc-extended")["fallbacks"].get<int>(), 12);
}

TEST(Faults, QpSolverIterationLimitIsAFallbackWithItsStatusLogged) {
  Json cfg = json::readFile(e2e::example("cs1-linear.json"));
  cfg["controllers"].erase("parent-child");
  cfg["controllers"]["tmpc"]["solver"]["options"] = {{"max_iterations", 1}};
  cfg["simulation"]["steps"] = 5;
  const Outcome o = run("iteration-limit", cfg, "--verbose");
  EXPECT_EQ(o.cli.rc, 0) << o.cli.out;
  // a top level's first solve has no earlier plan: its fallback is the saturated terminal law, which
  // here violates the level's rows, so the run says that its guarantees are lost, and counts it
  EXPECT_TRUE(contains(o.cli.out, "tmpc: k=0 tmpc solve iteration limit; applying the saturated terminal law (no earlier plan), which violates"))
      << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "the recursive feasibility of paper Theorems 1-2 is lost at this step")) << o.cli.out;
  const Json s = summaryOf(o.out, "tmpc");
  EXPECT_EQ(s["fallbacks"].get<int>(), 5);
  EXPECT_EQ(s["infeasible_solves"].get<int>(), 0);  // a limit is not infeasibility
  EXPECT_EQ(s["fallbacks_without_guarantee"].get<int>(), 5);
  EXPECT_EQ(s["fallbacks_without_guarantee_per_level"]["tmpc"].get<int>(), 5);
}

TEST(Faults, NlpSolverTimeLimitIsAFallbackWithItsStatusLogged) {
  Json cfg = faultyCs2("none", "both", 0);
  cfg["controllers"]["tmpc-extended"]["solver"]["options"] = {{"time_limit", 1e-12}};
  const Outcome o = run("time-limit", cfg, "--verbose");
  EXPECT_EQ(o.cli.rc, 0) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "k=0 tmpc-extended solve time limit; applying the saturated terminal law (no earlier plan)")) << o.cli.out;
  EXPECT_EQ(summaryOf(o.out, "tmpc-extended")["fallbacks"].get<int>(), 12);
}

TEST(Faults, InitialStateOutsideEveryFeasibleRegionSaysHowFarOutside) {
  Json cfg = json::readFile(e2e::example("cs1-linear.json"));
  cfg["simulation"]["x0"] = {9000, 0};
  const Outcome o = run("x0-outside", cfg);
  EXPECT_EQ(o.cli.rc, 1) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "/simulation/x0: x0 = [9000, 0] lies outside the feasible region of every controller")) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "x0-outside/config.json: /simulation/x0: x0 = [9000, 0]"))
      << o.cli.out;  // the file first, as for every error in a hierarchy file
  // ray-shooting distances of docs/results.md: 8290 (Parent-Child), 2987 (TMPC)
  EXPECT_TRUE(contains(o.cli.out, "parent-child: feasible up to 8290.")) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "tmpc: feasible up to 2987.")) << o.cli.out;
  EXPECT_TRUE(contains(o.cli.out, "709.7")) << o.cli.out;  // 9000 - 8290.3 outside for the stack
  EXPECT_FALSE(fs::exists(o.out / "tmpc" / "summary.json"));  // nothing was run
}

namespace {
// Case study 1 with its disturbance read from a CSV file holding `csv`; returns the CLI's outcome.
e2e::Cli runWithDisturbanceFile(const std::string& name, const std::string& csv, fs::path& file) {
  Json cfg = json::readFile(e2e::example("cs1-linear.json"));
  const fs::path dir = e2e::scratch(name);
  file = dir / "w.csv";
  std::ofstream(file) << csv;
  cfg["simulation"]["disturbance"] = {{"kind", "file"}, {"file", "w.csv"}};
  return runCli("run " + e2e::writeConfig(dir, cfg) + " -o " + (dir / "out").string());
}
}  // namespace

TEST(Faults, DisturbanceFileShorterThanTheRun) {
  fs::path file;
  const e2e::Cli r = runWithDisturbanceFile("short-file", "w1,w2\n0.1,0.2\n-0.3,0.4\n0.5,-0.6\n", file);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, file.string() + ": holds 3 disturbance rows, the run needs 60")) << r.out;
}

TEST(Faults, DisturbanceFileWithTheWrongWidth) {
  fs::path file;
  const e2e::Cli r = runWithDisturbanceFile("wide-file", "0.1,0.2\n0.1,0.2,0.3\n", file);
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(contains(r.out, file.string() + ":2: expected 2 columns (one per state), got 3")) << r.out;
}

TEST(Faults, OutputFolderThatCannotBeCreated) {
  const fs::path dir = e2e::scratch("unwritable");
  std::ofstream(dir / "a-file") << "not a folder\n";
  const std::string out = (dir / "a-file" / "out").string();
  for (const std::string cmd : {"run", "montecarlo --runs 1"}) {
    const e2e::Cli r = runCli(cmd + " " + e2e::example("cs1-linear.json") + " -o " + out);
    EXPECT_EQ(r.rc, 1) << cmd << ": " << r.out;
    EXPECT_TRUE(contains(r.out, "cannot create output folder '" + out + "'")) << cmd << ": " << r.out;
  }
}

TEST(Faults, SigtermDuringARunKeepsTheStepsAndMarksTheSummaryIncomplete) {
  Json cfg = json::readFile(e2e::example("cs1-linear.json"));
  cfg["controllers"].erase("parent-child");
  cfg["simulation"]["steps"] = 200000;  // cannot finish before the signal
  const fs::path dir = e2e::scratch("sigterm");
  const std::string file = e2e::writeConfig(dir, cfg);
  const int rc = e2e::runCliAndSignal("run " + file + " -o " + (dir / "out").string() + " --no-progress", "TERM",
                                      (dir / "out" / "disturbance.csv").string(), 1.0, (dir / "log").string());
  EXPECT_EQ(rc, 130);
  const Json s = summaryOf(dir / "out", "tmpc");
  EXPECT_FALSE(s["complete"].get<bool>());
  EXPECT_TRUE(s["error"].is_null());
  EXPECT_GT(s["steps"].get<int>(), 0);
}
