// pcmpc montecarlo / merge through the real CLI: shards merge into the unsplit campaign, results
// do not depend on threads, an interrupted campaign keeps its runs and resumes, a run replays from
// its seed and index; and 200 runs of each example (the paper's guarantees over many disturbances).
#include <gtest/gtest.h>

#include <algorithm>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "cli_helpers.hpp"
#include "json/json.hpp"
#include "campaign/montecarlo.hpp"

using namespace pcmpc;
using json::Json;
using e2e::contains;
using e2e::runCli;
namespace fs = std::filesystem;

namespace {

Json report(const fs::path& dir) { return json::readFile((dir / "report.json").string()); }

// run records without the timing field, sorted by (run, controller)
std::vector<Json> records(const fs::path& dir) {
  std::vector<Json> r = campaign::readRecords(dir.string());
  for (auto& j : r) {  // timing (not reproducible)
    j.erase("ms_per_iteration_mean");
    j.erase("ms_step_latency_max");
  }
  campaign::sortRecords(r);
  return r;
}

std::string cs1Short(const fs::path& dir, int steps) {
  Json cfg = json::readFile(e2e::example("cs1-linear.json"));
  cfg["simulation"]["steps"] = steps;
  return e2e::writeConfig(dir, cfg);
}

}  // namespace

TEST(MonteCarlo, SeedsAreDerivedFromTheCampaignSeedAndTheRunIndexAlone) {
  using Kind = sim::DisturbanceSpec::Kind;
  EXPECT_EQ(campaign::runDisturbance(5, 3).seed, campaign::runDisturbance(5, 3).seed);
  EXPECT_NE(campaign::runDisturbance(5, 3).seed, campaign::runDisturbance(5, 4).seed);
  EXPECT_NE(campaign::runDisturbance(5, 3).seed, campaign::runDisturbance(6, 3).seed);
  EXPECT_EQ(campaign::runDisturbance(5, 2).kind, Kind::Uniform);
  EXPECT_EQ(campaign::runDisturbance(5, 3).kind, Kind::Vertices);
}

TEST(MonteCarlo, QuantilesInterpolateBetweenOrderStatistics) {
  EXPECT_DOUBLE_EQ(campaign::quantile({3, 1, 2}, 0.5), 2.0);
  EXPECT_DOUBLE_EQ(campaign::quantile({0, 10}, 0.05), 0.5);
  EXPECT_DOUBLE_EQ(campaign::quantile({0, 10, 20, 30, 40}, 0.95), 38.0);
}

TEST(MonteCarlo, MergedShardsEqualTheUnsplitCampaignWhateverTheThreads) {
  const fs::path dir = e2e::scratch("mc-shards");
  const std::string cfg = cs1Short(dir, 30);
  const std::string common = "montecarlo " + cfg + " --runs 9 --seed 11 --no-progress";
  ASSERT_EQ(runCli(common + " --jobs 2 -o " + (dir / "all").string()).rc, 0);
  for (int k = 1; k <= 3; ++k) {
    const e2e::Cli r = runCli(common + " --shard " + std::to_string(k) + "/3 -o " + (dir / ("s" + std::to_string(k))).string());
    ASSERT_EQ(r.rc, 0) << r.out;
  }
  const e2e::Cli partial = runCli("merge " + (dir / "s1").string() + " " + (dir / "s3").string());
  EXPECT_EQ(partial.rc, 0) << partial.out;
  EXPECT_TRUE(contains(partial.out, "missing shards: [\"2/3\"]")) << partial.out;
  const e2e::Cli m = runCli("merge " + (dir / "s1").string() + " " + (dir / "s2").string() + " " + (dir / "s3").string() +
                            " -o " + (dir / "merged").string());
  ASSERT_EQ(m.rc, 0) << m.out;
  const Json a = report(dir / "all"), b = report(dir / "merged");
  EXPECT_EQ(a["controllers"], b["controllers"]);
  EXPECT_TRUE(b["complete"].get<bool>());
  EXPECT_EQ(b["runs_done"], 9);
  EXPECT_EQ(records(dir / "all"), records(dir / "merged"));  // bit-identical costs: threads and slices do not matter
  EXPECT_EQ(records(dir / "all").size(), 18u);                 // 9 runs x 2 controllers
}

TEST(MonteCarlo, SlicesOfAnotherCampaignAreNotMerged) {
  const fs::path dir = e2e::scratch("mc-mismatch");
  const std::string cfg = cs1Short(dir, 10);
  ASSERT_EQ(runCli("montecarlo " + cfg + " --runs 2 --seed 1 --shard 1/2 -o " + (dir / "a").string()).rc, 0);
  ASSERT_EQ(runCli("montecarlo " + cfg + " --runs 2 --seed 2 --shard 2/2 -o " + (dir / "b").string()).rc, 0);
  const e2e::Cli m = runCli("merge " + (dir / "a").string() + " " + (dir / "b").string());
  EXPECT_EQ(m.rc, 1);
  EXPECT_TRUE(contains(m.out, "does not belong to the campaign of")) << m.out;
  // and a folder holding one campaign refuses another
  const e2e::Cli r = runCli("montecarlo " + cfg + " --runs 2 --seed 3 --shard 1/2 -o " + (dir / "a").string());
  EXPECT_EQ(r.rc, 1);
  EXPECT_TRUE(contains(r.out, "holds another campaign")) << r.out;
}

TEST(MonteCarlo, InterruptedCampaignKeepsItsRunsAndResumesToTheSameReport) {
  const fs::path dir = e2e::scratch("mc-interrupt");
  // more runs than can finish before the signal; shorter under the sanitizers (about 30x slower)
  const bool quick = pcmpcTestCount(10) == 1;
  const std::string cfg = cs1Short(dir, quick ? 20 : 60);
  const int runs = quick ? 24 : 80;
  const std::string args = "montecarlo " + cfg + " --runs " + std::to_string(runs) + " --seed 4 --no-progress -o ";
  // signalled as soon as the first run is recorded
  const int rc = e2e::runCliAndSignal(args + (dir / "cut").string(), "TERM", (dir / "cut" / "runs.jsonl").string(), 0.0,
                                      (dir / "log").string());
  EXPECT_EQ(rc, 130);
  const auto kept = records(dir / "cut");
  EXPECT_GT(kept.size(), 0u);
  EXPECT_LT(kept.size(), 2u * runs);
  EXPECT_FALSE(report(dir / "cut")["complete"].get<bool>());
  // a torn last line, as if killed while writing, is dropped on resume
  std::ofstream(dir / "cut" / "runs.jsonl", std::ios::app) << "{\"run\": 3, \"contr";
  const e2e::Cli resumed = runCli(args + (dir / "cut").string());
  ASSERT_EQ(resumed.rc, 0) << resumed.out;
  ASSERT_EQ(runCli(args + (dir / "whole").string()).rc, 0);
  EXPECT_EQ(report(dir / "cut")["controllers"], report(dir / "whole")["controllers"]);
  EXPECT_EQ(records(dir / "cut"), records(dir / "whole"));
}

TEST(MonteCarlo, ReplayReproducesOneRunWithItsTrajectories) {
  const fs::path dir = e2e::scratch("mc-replay");
  const std::string cfg = cs1Short(dir, 20);
  ASSERT_EQ(runCli("montecarlo " + cfg + " --runs 4 --seed 9 -o " + (dir / "c").string()).rc, 0);
  const e2e::Cli r = runCli("montecarlo " + cfg + " --seed 9 --replay 3 -o " + (dir / "c").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  for (const auto& rec : records(dir / "c")) {
    if (rec["run"] != 3) continue;
    const Json s = json::readFile((dir / "c" / "run-3" / rec["controller"].get<std::string>() / "summary.json").string());
    EXPECT_EQ(s["total_cost"], rec["total_cost"]) << rec["controller"];
  }
  // a run folder like `run`'s, which `pcmpc plot` reads (sets.json was missing, and plot failed)
  EXPECT_TRUE(fs::exists(dir / "c" / "run-3" / "sets.json"));
  EXPECT_TRUE(fs::exists(dir / "c" / "run-3" / "disturbance.csv"));
}

TEST(MonteCarlo, RunsThatFailAreRecordedWithTheirErrorAndTheCampaignGoesOn) {
  Json cfg = json::readFile(e2e::example("cs2-nonlinear.json"));
  cfg["controllers"] = {{"tmpc-extended", cfg["controllers"]["tmpc-extended"]}};
  cfg["plugin_paths"] = {PCMPC_FAULT_PLUGIN_DIR};
  cfg["system"]["model"] = {{"plugin", "faulty"}, {"options", {{"fault", "throw"}, {"in", "calc"}, {"after_calls", 300}}}};
  const fs::path dir = e2e::scratch("mc-faulty");
  const e2e::Cli r = runCli("montecarlo " + e2e::writeConfig(dir, cfg) + " --runs 3 --jobs 2 --allow-file-plugin-paths -o " + (dir / "c").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  const Json c = report(dir / "c")["controllers"]["tmpc-extended"];
  EXPECT_EQ(c["failed_runs"], 3);
  EXPECT_EQ(c["failed_run_indices"], Json({0, 1, 2}));
  for (const auto& rec : records(dir / "c")) EXPECT_TRUE(contains(rec["error"].get<std::string>(), "simulated failure"));
}

namespace {
// 200 runs of an example; every named controller: no constraint violation (states, and commanded
// inputs before saturation), no tube exit at any level but those in `mayExit` (a level name whose
// tube guarantee is known not to hold, printed in the table), no input saturation, and
// convergence in every run.
void twoHundredRuns(const std::string& example, const std::vector<std::string>& stacks,
                    const std::vector<std::string>& mayExit = {}) {
  const fs::path dir = e2e::scratch("mc200-" + example);
  const int runs = pcmpcTestCount(200, 10);
  const e2e::Cli r = runCli("montecarlo " + e2e::example(example) + " --runs " + std::to_string(runs) +
                            " --seed 2026 --jobs 2 --no-progress -o " + (dir / "c").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  std::cout << r.out;  // the table: what the baselines do on the same disturbances
  const Json rep = report(dir / "c");
  ASSERT_TRUE(rep["complete"].get<bool>());
  for (const auto& name : stacks) {
    const Json& c = rep["controllers"][name];
    EXPECT_EQ(c["runs"], runs) << name;
    EXPECT_EQ(c["failed_runs"], 0) << name;
    EXPECT_EQ(c["runs_with_constraint_violations"], 0) << name;
    EXPECT_EQ(c["constraint_violation_steps"], 0) << name;
    EXPECT_EQ(c["input_violation_steps"], 0) << name;
    EXPECT_EQ(c["state_violation_steps"], 0) << name;
    for (const auto& [level, n] : c["tube_violations_per_level"].items())
      if (std::find(mayExit.begin(), mayExit.end(), level) == mayExit.end()) {
        EXPECT_EQ(n.get<int>(), 0) << level;
      }
    EXPECT_EQ(c["input_saturations"], 0) << name;
    EXPECT_DOUBLE_EQ(c["convergence_rate"].get<double>(), 1.0) << name;
  }
}
}  // namespace

TEST(MonteCarlo, CaseStudy1TwoHundredRuns) { twoHundredRuns("cs1-linear.json", {"parent-child"}); }
// Case study 2: the Parent-Child stack's Child and tmpc-robust use the compensated ancillary law
// and its mRPI tube; the paper's baselines (box tube |e| <= 0.04 < |w| <= 0.1) leave their tubes,
// which the table printed by twoHundredRuns reports. The Parent's tube is left by the warm-start
// plans near x0, where the paper's model-error bound W^P does not hold (test_examples_e2e checks
// that this happens only there).
TEST(MonteCarlo, CaseStudy2TwoHundredRuns) {
  twoHundredRuns("cs2-nonlinear.json", {"parent-child", "tmpc-robust"}, {"parent-child/parent 1"});
}
TEST(MonteCarlo, ThreeLevelTwoHundredRuns) { twoHundredRuns("three-level.json", {"three-level"}); }

namespace {
// Deadline mode (DESIGN section 8): the same stack three times in one campaign: without deadline,
// with a Child deadline of 1 ns (spent before the solver starts, whatever the machine: every timed
// Child solve is cut and the candidate, Theorem 2's warm start, is applied), and with 50 us (some
// solves cut; a cut solver's last iterate replaces the candidate when it is feasible and cheaper).
// The guarantees do not depend on optimality: no constraint violation and no exit from the Child's
// tube in either; the cost given up is printed.
void deadlineCampaign(const std::string& example, const std::vector<std::string>& mayExit) {
  const fs::path dir = e2e::scratch("mc-deadline-" + example);
  Json cfg = json::readFile(e2e::example(example));
  Json pc = cfg["controllers"]["parent-child"];
  Json cut = pc, some = pc;
  cut["levels"].back()["deadline_ms"] = 1e-6;
  some["levels"].back()["deadline_ms"] = 0.05;
  cfg["controllers"] = Json{{"parent-child", pc}, {"cut", cut}, {"some", some}};
  const int runs = pcmpcTestCount(200, 20);
  const int steps = cfg["simulation"]["steps"].get<int>();
  const e2e::Cli r = runCli("montecarlo " + e2e::writeConfig(dir, cfg) + " --runs " + std::to_string(runs) +
                            " --seed 2026 --jobs 2 --no-progress -o " + (dir / "c").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  std::cout << r.out;
  const Json rep = report(dir / "c");
  const Json& full = rep["controllers"]["parent-child"];
  EXPECT_EQ(full["deadline_fallbacks"], 0);
  for (const std::string name : {"cut", "some"}) {
    const Json& c = rep["controllers"][name];
    EXPECT_EQ(c["failed_runs"], 0) << name;
    EXPECT_EQ(c["constraint_violation_steps"], 0) << name;
    EXPECT_EQ(c["input_violation_steps"], 0) << name;
    EXPECT_EQ(c["input_saturations"], 0) << name;
    EXPECT_EQ(c["tube_violations_per_level"][name + "/child"], 0) << name;
    EXPECT_EQ(c["tube_violations_per_level"][name + "/secondary"], 0) << name;
    for (const auto& [level, n] : c["tube_violations_per_level"].items()) {
      const std::string same = "parent-child/" + level.substr(level.find('/') + 1);
      if (std::find(mayExit.begin(), mayExit.end(), same) == mayExit.end()) {
        EXPECT_EQ(n.get<int>(), 0) << level;
      } else {  // a known exit (the model-error bound near x0): no more of them than without deadline
        EXPECT_LE(n.get<int>(), full["tube_violations_per_level"][same].get<int>()) << level;
      }
    }
    std::cout << example << " " << name << ": deadline fallbacks " << c["deadline_fallbacks"] << " in " << runs * steps
              << " steps (last iterates applied " << c["deadline_iterates_applied"] << "); cost median " << c["cost"]["median"]
              << " against " << full["cost"]["median"] << " without deadline ("
              << 100.0 * (c["cost"]["median"].get<double>() / full["cost"]["median"].get<double>() - 1.0) << " %)\n";
  }
  EXPECT_GE(rep["controllers"]["cut"]["deadline_fallbacks"].get<int>(), runs * steps / 2) << "most Child solves are cut";
}
}  // namespace

namespace {
// Asynchronous Parent (docs/composing-hierarchies.md): the stack synchronous, with the Parent's delay
// d = M (its solve overlaps every Child step of its period) and d = 1, in one campaign on the same
// disturbances. Guarantees: no constraint violation, no tube exit at any level beyond the known
// ones (no more than the synchronous stack), and plans adopted from the worker (that they change
// the closed loop is test_async_parent's). The cost difference to the synchronous stack is printed.
void asyncCampaign(const std::string& example, const std::vector<std::string>& mayExit, int steps) {
  const fs::path dir = e2e::scratch("mc-async-" + example);
  Json cfg = json::readFile(e2e::example(example));
  Json pc = cfg["controllers"]["parent-child"];
  Json full = pc, one = pc;
  const int M = pc["levels"][0].value("update_every", 1);
  full["levels"][0]["async"] = {{"delay", M}};
  one["levels"][0]["async"] = {{"delay", 1}};
  cfg["controllers"] = Json{{"parent-child", pc}, {"async", full}, {"async1", one}};
  cfg["simulation"]["steps"] = steps;
  const int runs = pcmpcTestCount(200, 20);
  const e2e::Cli r = runCli("montecarlo " + e2e::writeConfig(dir, cfg) + " --runs " + std::to_string(runs) +
                            " --seed 2026 --jobs 2 --no-progress -o " + (dir / "c").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  std::cout << r.out;
  const Json rep = report(dir / "c");
  const Json& sync = rep["controllers"]["parent-child"];
  EXPECT_EQ(sync["async_plans_adopted"], 0);
  for (const std::string name : {"async", "async1"}) {
    const Json& c = rep["controllers"][name];
    EXPECT_EQ(c["failed_runs"], 0) << name;
    EXPECT_EQ(c["constraint_violation_steps"], 0) << name;
    EXPECT_EQ(c["input_violation_steps"], 0) << name;
    EXPECT_EQ(c["input_saturations"], 0) << name;
    // cs2's first corridor problems near x0 are infeasible in the synchronous stack too (docs/results.md)
    EXPECT_LE(c["fallbacks"].get<int>(), sync["fallbacks"].get<int>()) << name;
    EXPECT_EQ(c["async_plans_late"], 0) << name;
    EXPECT_GT(c["async_plans_adopted"].get<int>(), 0) << name << ": the Parent's periodic plans come from the worker";
    EXPECT_DOUBLE_EQ(c["convergence_rate"].get<double>(), 1.0) << name;
    for (const auto& [level, n] : c["tube_violations_per_level"].items()) {
      const std::string same = "parent-child/" + level.substr(level.find('/') + 1);
      if (std::find(mayExit.begin(), mayExit.end(), same) == mayExit.end()) {
        EXPECT_EQ(n.get<int>(), 0) << level;
      } else {
        EXPECT_LE(n.get<int>(), sync["tube_violations_per_level"][same].get<int>()) << level;
      }
    }
    std::cout << example << " " << name << ": plans adopted " << c["async_plans_adopted"] << ", rejected " << c["async_plans_rejected"]
              << ", late " << c["async_plans_late"]
              << "; cost median " << c["cost"]["median"] << " against " << sync["cost"]["median"] << " synchronous ("
              << 100.0 * (c["cost"]["median"].get<double>() / sync["cost"]["median"].get<double>() - 1.0)
              << " %); max step latency " << rep["timing_ms_per_iteration"][name]["max_step_latency"] << " ms against "
              << rep["timing_ms_per_iteration"]["parent-child"]["max_step_latency"] << " ms\n";
  }
}
}  // namespace

// cs1 runs 80 steps instead of 60: without re-anchoring, the Parent reaches the target's
// neighbourhood later (the hand-over at step 63 instead of 53 on the example's disturbance).
TEST(MonteCarlo, CaseStudy1WithAnAsynchronousParentKeepsEveryConstraintAndTube) { asyncCampaign("cs1-linear.json", {}, 80); }
TEST(MonteCarlo, CaseStudy2WithAnAsynchronousParentKeepsEveryConstraintAndTube) {
  asyncCampaign("cs2-nonlinear.json", {"parent-child/parent 1"}, 40);
}

TEST(MonteCarlo, CaseStudy1WithAChildDeadlineSoTightThatMostSolvesAreCutKeepsEveryConstraint) {
  deadlineCampaign("cs1-linear.json", {});
}
TEST(MonteCarlo, CaseStudy2WithAChildDeadlineSoTightThatMostSolvesAreCutKeepsEveryConstraint) {
  deadlineCampaign("cs2-nonlinear.json", {"parent-child/parent 1"});
}
