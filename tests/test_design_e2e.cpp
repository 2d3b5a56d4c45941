// `pcmpc design` end to end: the real command on the system files of examples/designed/systems,
// its output file validated and run in a Monte Carlo campaign from the start region (0
// violations, start states inside the region), the usage errors, a region it cannot cover, and
// the committed designed examples (examples/designed/*.json) still valid.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_helpers.hpp"

namespace {

using namespace pcmpc::e2e;
using pcmpc::json::Json;

std::string system(const std::string& name) { return example("designed/systems/" + name + ".json"); }

TEST(DesignE2E, DesignedStackValidatesAndRunsACampaignFromTheRegion) {
  const auto dir = scratch("design-cs1");
  const std::string file = (dir / "cs1.json").string();
  const Cli d = runCli("design " + system("cs1") + " --start '{\"lower\": [1000, 0], \"upper\": [2700, 0]}' --budget-ms 200 -o " + file);
  ASSERT_EQ(d.rc, 0) << d.out;
  EXPECT_TRUE(contains(d.out, "2 levels (a Parent-Child stack)")) << d.out;
  EXPECT_TRUE(contains(d.out, "parent 1 (top)"));
  EXPECT_TRUE(contains(d.out, "hand-over (paper eq. EP_stability)"));
  EXPECT_FALSE(contains(d.out, "NO ")) << "every certificate holds";
  EXPECT_TRUE(contains(d.out, "met"));
  const Json cfg = pcmpc::json::readFile(file);
  EXPECT_TRUE(cfg["controllers"].contains("tmpc"));
  EXPECT_EQ(cfg["controllers"]["designed"]["type"], "stack");
  EXPECT_EQ(cfg["simulation"]["x0_region"]["lower"], Json::array({1000, 0}));
  const Cli v = runCli("validate --strict " + file);
  EXPECT_EQ(v.rc, 0) << v.out;
  const int runs = pcmpcTestCount(20, 4);
  const Cli mc = runCli("montecarlo " + file + " --runs " + std::to_string(runs) + " --jobs 2 --no-progress -o " + (dir / "mc").string());
  ASSERT_EQ(mc.rc, 0) << mc.out;
  const Json report = pcmpc::json::readFile((dir / "mc" / "report.json").string());
  for (const char* c : {"designed", "tmpc"}) {
    const Json& r = report["controllers"][c];
    EXPECT_EQ(r["complete_runs"], runs) << c;
    EXPECT_EQ(r["runs_with_constraint_violations"], 0) << c;
    EXPECT_EQ(r["runs_with_tube_violations"], 0) << c;
    EXPECT_EQ(r["fallbacks"], 0) << c;
  }
  // every run started in the region, and not all at the same point
  std::ifstream in(dir / "mc" / "runs.jsonl");
  std::string line;
  double lo = 1e9, hi = -1e9;
  while (std::getline(in, line)) {
    const Json rec = Json::parse(line);
    const double x1 = rec["x0"][0];
    EXPECT_GE(x1, 1000);
    EXPECT_LE(x1, 2700);
    EXPECT_EQ(rec["x0"][1], 0.0);
    lo = std::min(lo, x1);
    hi = std::max(hi, x1);
  }
  EXPECT_GT(hi - lo, 100);
}

// `pcmpc design SYSTEM(cs1) ARGS` exits with `rc` and says `text`.
void expectDesign(const std::string& args, int rc, const std::string& text) {
  const Cli c = runCli("design " + system("cs1") + " " + args);
  EXPECT_EQ(c.rc, rc) << args << "\n" << c.out;
  EXPECT_TRUE(contains(c.out, text)) << args << "\n" << c.out;
}

TEST(DesignE2E, UsageErrors) {
  expectDesign("--budget-ms 2", 2, "--start REGION is required");
  expectDesign("--start '{\"lower\": [0, 0], \"upper\": [1, 0]}' --budget-ms fast", 2, "--budget-ms: expected a number of milliseconds > 0, got 'fast'");
  // a mistake in the box given on the command line is a command-line mistake (exit 2)
  expectDesign("--start '{\"lower\": [0], \"upper\": [1]}' --budget-ms 2", 2, "--start: /lower: expected 2 entries (one per state), got 1");
  expectDesign("--start '{\"lower\": [0, 0], \"upper\": [1, 0], \"uper\": [1, 1]}' --budget-ms 2", 2, "--start: unknown key \"uper\"");
  // one in a CSV file is an input mistake (exit 1), at its line; a first line with a number is no header
  const auto dir = scratch("design-usage");
  std::ofstream(dir / "typo.csv") << "2700,O\n1000,0\n";
  expectDesign("--start " + (dir / "typo.csv").string() + " --budget-ms 2", 1, "typo.csv:1: 'O' is not a number");
  const Cli g = runCli("design");
  EXPECT_EQ(g.rc, 2);
  EXPECT_TRUE(contains(g.out, "a SYSTEM file is required")) << g.out;
  // an unwritable output is found before the design's work
  expectDesign("--start '{\"lower\": [0, 0], \"upper\": [1, 0]}' --budget-ms 2 -o /proc/nope/x.json", 1, "/proc/nope");
}

TEST(DesignE2E, ARegionBeyondTheLevelCapSaysWhatIsNeeded) {
  const auto dir = scratch("design-cap");
  const Cli d = runCli("design " + system("cs1-wide") + " --start '{\"lower\": [20000, 0], \"upper\": [20000, 0]}' --budget-ms 200 --max-levels 2 -o " +
                       (dir / "x.json").string());
  EXPECT_EQ(d.rc, 1) << d.out;
  EXPECT_TRUE(contains(d.out, "would need: more levels (--max-levels 3)")) << d.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.json")) << "no partial design is written";
}

TEST(DesignE2E, MoreDecisionsLetOneLevelReachFarther) {
  const auto dir = scratch("design-decisions");
  const std::string start = " --start '{\"lower\": [1000, 0], \"upper\": [2700, 0]}' --budget-ms 200 --max-levels 1";
  const Cli a = runCli("design " + system("cs1") + start + " -o " + (dir / "a.json").string());
  EXPECT_EQ(a.rc, 1);
  EXPECT_TRUE(contains(a.out, "the TMPC needs horizon 54")) << a.out;
  EXPECT_TRUE(contains(a.out, "--decisions 54")) << a.out;
  const Cli b = runCli("design " + system("cs1") + start + " --decisions 60 -o " + (dir / "b.json").string());
  EXPECT_EQ(b.rc, 0) << b.out;
  EXPECT_EQ(pcmpc::json::readFile((dir / "b.json").string())["controllers"]["designed"]["horizon"], 54);
}

TEST(DesignE2E, TheCommittedDesignedExamplesValidate) {
  // every check and design (--strict); under PCMPC_TEST_QUICK (sanitizers) the checks without the
  // set computations, and the full design of the two-level case only
  const bool quick = pcmpcTestCount(10) < 10;
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(example("designed"))) {
    if (e.path().extension() != ".json") continue;
    const bool full = !quick || e.path().filename() == "cs1-two-level.json";
    const Cli v = runCli(std::string("validate ") + (full ? "--strict " : "--no-sets ") + e.path().string());
    EXPECT_EQ(v.rc, 0) << e.path() << "\n" << v.out;
    ++n;
  }
  EXPECT_GE(n, 7);
}

}  // namespace
