// Unit: framework/io/run_json -- summary.json and trajectory.csv of a typed run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/run_json.hpp"
#include "json/json.hpp"

using namespace pcmpc;

namespace {
sim::RunResult aRun() {
  sim::RunResult r;
  r.x = (Eigen::MatrixXd(1, 3) << 4, 2, 1).finished();
  for (int k = 0; k < 2; ++k) {
    hierarchy::StepRecord s;
    s.k = k;
    s.phase = hierarchy::Phase::Parents;
    s.activeParents = 1;
    s.u = Eigen::VectorXd::Constant(1, -k - 0.5);
    s.z = Eigen::VectorXd::Constant(1, 3.0 - k);
    s.parentZ = {Eigen::VectorXd::Constant(1, 7.0)};
    s.levelMs = {0.25, 0.5};
    s.tubeViolation = {0.0, 1e-3 * k};
    s.stageCost = 10.0 + k;
    s.totalMs = 1.0;
    r.steps.push_back(s);
  }
  sim::RunSummary& m = r.summary;
  m.controller = "c";
  m.steps = 2;
  m.complete = true;
  m.totalCost = 21.0;
  m.finalState = Eigen::VectorXd::Constant(1, 1.0);
  m.levels.resize(2);
  m.levels[0].name = "c/child";
  m.levels[0].tubeViolations = 2;
  m.levels[1].name = "c/parent 1";
  m.levels[1].tubeViolations = 3;
  m.levels[1].maxWarmStartViolation = -0.5;
  m.perIteration = sim::timeStats({1.0, 3.0, 2.0});
  m.phaseSwitchSteps = {1};
  m.tubeGuarantees = {{"c/child", {tube::Guarantee::Certified, ""}},
                      {"c/parent 1", {tube::Guarantee::None, "no certificate"}},
                      {"c/parent 2", {tube::Guarantee::Sampled, "W^P checked against samples"}}};
  return r;
}
}  // namespace

TEST(RunJson, TheSummaryCarriesEveryTypedField) {
  const json::Json j = io::toJson(aRun().summary);
  EXPECT_TRUE(j["error"].is_null());  // no error: null, not ""
  EXPECT_EQ(j["total_cost"], 21.0);
  EXPECT_EQ(j["tube_violations"]["c/child"], 2);
  EXPECT_EQ(j["tube_violations"]["c/parent 1"], 3);
  EXPECT_EQ(j["warm_start_max_violation"].size(), 1u);  // only the level that has one
  EXPECT_EQ(j["warm_start_max_violation"]["c/parent 1"], -0.5);
  EXPECT_EQ(j["solve_time_ms"]["per_iteration"]["median"], 2.0);
  EXPECT_EQ(j["solve_time_ms"]["per_iteration"]["count"], 3);
  EXPECT_EQ(j["step_latency_ms"]["max"], 3.0);
  EXPECT_EQ(j["phase_switch_steps"], json::Json::array({1}));
  EXPECT_EQ(j["tube_guarantees"]["c/child"], json::Json({{"guarantee", "certified"}}));
  EXPECT_EQ(j["tube_guarantees"]["c/parent 1"]["guarantee"], "none");
  EXPECT_EQ(j["tube_guarantees"]["c/parent 1"]["why_not"], "no certificate");
  EXPECT_EQ(j["tube_guarantees"]["c/parent 2"]["guarantee"], "sampled");
  EXPECT_EQ(j["tube_guarantees"]["c/parent 2"]["sampled"], "W^P checked against samples");
  EXPECT_EQ(j["levels_without_tube_guarantee"], json::Json::array({"c/parent 1"}));
  EXPECT_EQ(j["levels_with_sampled_tube_guarantee"], json::Json::array({"c/parent 2"}));
  sim::RunSummary failed = aRun().summary;
  failed.error = "step 1: the sensor failed";
  EXPECT_EQ(io::toJson(failed)["error"], "step 1: the sensor failed");
}

TEST(RunJson, TheTrajectoryHasOneRowPerStepWithItsColumns) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "pcmpc-test-run-json";
  std::filesystem::remove_all(dir);
  io::writeResults(dir.string(), aRun(), {"c/child", "c/parent 1"});
  std::ifstream in(dir / "c" / "trajectory.csv");
  std::string header, row0, row1, extra;
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  EXPECT_FALSE(std::getline(in, extra));
  EXPECT_EQ(header, "k,phase,x1,u1,z1,p1_z1,stage_cost,cumulative_cost,viol_state,viol_input,viol_tube[c/child],"
                    "viol_tube[c/parent 1],ms[c/child],ms[c/parent 1],ms_total");
  EXPECT_EQ(row0, "0,P1,4,-0.5,3,7,10,10,0,0,0,0,0.25,0.5,1");
  EXPECT_EQ(row1, "1,P1,2,-1.5,2,7,11,21,0,0,0,0.001,0.25,0.5,1");
  json::Json summary = io::toJson(aRun().summary);
  summary["plugins"] = json::Json::array();  // (none given)
  EXPECT_EQ(json::readFile((dir / "c" / "summary.json").string()), summary);
  // the libraries loaded, as plugin::Registry::loaded records them
  const plugin::LoadedPlugin lib{plugin::Family::QpSolver, "dense-active-set", "1.0.0", "/x/pcmpc-qp-dense-active-set.so",
                                 std::string(64, 'a')};
  io::writeResults(dir.string(), aRun(), {"c/child", "c/parent 1"}, {lib});
  EXPECT_EQ(json::readFile((dir / "c" / "summary.json").string())["plugins"],
            json::Json::parse(R"([{"family": "qp_solver", "name": "dense-active-set", "path": "/x/pcmpc-qp-dense-active-set.so",
                                   "version": "1.0.0", "sha256": ")" + std::string(64, 'a') + R"("}])"));
}
