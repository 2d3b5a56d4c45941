// Unit: the pcmpc command line (framework/cli/main.cpp), through the real command -- help and
// version, the options each command takes, exit codes (0 done, 1 bad input, 2 bad command line,
// never 3 "internal error" or a crash for bad input), validate --strict and --no-sets.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "cli_helpers.hpp"
#include "config/hierarchy.hpp"
#include "json/json.hpp"

using namespace pcmpc;
using json::Json;
using e2e::Cli;
using e2e::contains;
using e2e::runCli;
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kCommands = {"run",        "validate", "sets",    "bench", "horizon", "check-model",
                                            "montecarlo", "merge",    "plugins", "plot",  "help"};

const char* kStdout = "2>/dev/null";
const char* kStderr = "2>&1 >/dev/null";

Json caseStudy1() { return json::readFile(e2e::example("cs1-linear.json")); }

// Writes `text` to a fresh folder's `name` and returns the path.
std::string writeText(const std::string& test, const std::string& text, const std::string& name = "h.json") {
  const fs::path p = e2e::scratch(test) / name;
  std::ofstream(p) << text;
  return p.string();
}

void expectUserError(const Cli& r, std::initializer_list<std::string> fragments) {
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_FALSE(contains(r.out, "internal error")) << r.out;
  for (const auto& f : fragments) EXPECT_TRUE(contains(r.out, f)) << "'" << f << "' missing in:\n" << r.out;
}

void expectUsageError(const std::string& args, const std::string& fragment) {
  const Cli r = runCli(args);
  EXPECT_EQ(r.rc, 2) << args << "\n" << r.out;
  EXPECT_TRUE(contains(r.out, fragment)) << args << ": '" << fragment << "' missing in:\n" << r.out;
}

}  // namespace

TEST(Cli, HelpPrintsTheUsageOfEveryCommandToStdout) {
  for (const std::string flag : {"--help", "-h", "help"}) {
    const Cli out = runCli(flag, kStdout);
    EXPECT_EQ(out.rc, 0) << flag;
    EXPECT_EQ(out.out.rfind("usage: pcmpc <command> [arguments]\n", 0), 0u) << flag << "\n" << out.out;
    for (const auto& c : kCommands) EXPECT_TRUE(contains(out.out, "\n  " + c + " ") || contains(out.out, "\n  " + c + "\n")) << c;
    EXPECT_TRUE(contains(out.out, "exit codes: 0 done; 1 error in the input")) << out.out;
    EXPECT_EQ(runCli(flag, kStderr).out, "") << flag;
  }
}

TEST(Cli, HelpOfEachCommandGoesToStdoutAndMatchesCommandDashDashHelp) {
  for (const auto& c : kCommands) {
    const Cli h = runCli("help " + c, kStdout);
    EXPECT_EQ(h.rc, 0) << c;
    EXPECT_EQ(h.out.rfind("usage: pcmpc " + c, 0), 0u) << h.out;
    if (c != "help") {
      EXPECT_TRUE(contains(h.out, "writes")) << c << ": says what it writes\n" << h.out;
    }
    EXPECT_EQ(runCli(c + " --help", kStdout).out, h.out) << c;
  }
  expectUsageError("help frobnicate", "help: unknown command 'frobnicate'");
}

// Every option a command's help lists is accepted by the command, every other one is refused, and
// the usage lines of the help show each accepted option.
TEST(Cli, EachCommandTakesExactlyTheOptionsItsHelpLists) {
  const std::map<std::string, std::string> values = {
      {"-o", "d"},          {"--controller", "c"}, {"--strict", ""},   {"--repeat", "2"}, {"--max", "3"},    {"--options", "{}"},
      {"--box", "[1]"},     {"--runs", "2"},       {"--seed", "1"},    {"--jobs", "1"},   {"--shard", "1/1"}, {"--replay", "0"},
      {"--allow-file-plugin-paths", ""}};
  for (const auto& c : kCommands) {
    const std::string help = runCli("help " + c, kStdout).out;
    const std::string usageLines = help.substr(0, help.find("\n\n"));
    for (const auto& [opt, value] : values) {
      const bool listed = contains(help, "\n  " + opt + " ") || contains(help, "\n  " + opt + ",");
      // a missing file or plugin: the command gets past its arguments and fails with 1
      std::string args = c + " /nonexistent/x " + opt + (value.empty() ? "" : " '" + value + "'");
      if (c == "horizon" && opt != "--controller") args += " --controller c";
      const Cli r = runCli(args);
      if (listed) {
        EXPECT_EQ(r.rc, 1) << args << "\n" << r.out;
        EXPECT_TRUE(contains(usageLines, opt)) << c << ": the usage lines do not show " << opt << "\n" << usageLines;
      } else {
        EXPECT_EQ(r.rc, 2) << args << "\n" << r.out;
        EXPECT_TRUE(contains(r.out, c + " does not take " + opt)) << args << "\n" << r.out;
      }
    }
  }
}

TEST(Cli, VersionIsTheProjectVersion) {
  const Cli v = runCli("--version", kStdout);
  EXPECT_EQ(v.rc, 0);
  EXPECT_EQ(v.out, std::string("pcmpc ") + PCMPC_VERSION + "\n");
}

TEST(Cli, CommandLineMistakesExitTwoWithAMessage) {
  const Cli none = runCli("", kStderr);
  EXPECT_EQ(none.rc, 2);
  EXPECT_TRUE(contains(none.out, "usage: pcmpc")) << none.out;  // on stderr: it was not asked for
  expectUsageError("frobnicate", "unknown command 'frobnicate'");
  expectUsageError("run", "run: a CONFIG file is required");
  expectUsageError("check-model", "check-model: the model plugin's NAME is required");
  expectUsageError("merge", "merge: a DIR is required");
  expectUsageError("validate a.json --bogus", "unknown option '--bogus'");
  expectUsageError("validate a.json b.json", "unexpected argument 'b.json'");
  expectUsageError("plugins extra", "unexpected argument 'extra'");
  expectUsageError("run a.json -o", "-o needs a folder");
  expectUsageError("montecarlo a.json --runs many", "--runs: expected a whole number >= 1, got 'many'");
  expectUsageError("montecarlo a.json --runs 0", "--runs: expected a whole number >= 1, got 0");
  expectUsageError("montecarlo a.json --seed -1", "--seed: expected a whole number >= 0, got '-1'");
  expectUsageError("montecarlo a.json --shard 3/2", "--shard 3/2: need 1 <= K <= N");
  expectUsageError("montecarlo a.json --shard 0/8", "--shard 0/8: need 1 <= K <= N");
  expectUsageError("montecarlo a.json --shard 3-8", "--shard: expected K/N with whole numbers (e.g. 3/8), got '3-8'");
  expectUsageError("bench a.json --repeat 1.5", "--repeat: expected a whole number >= 1, got '1.5'");
  expectUsageError("horizon a.json", "horizon: name one controller with --controller NAME");
  expectUsageError("validate a.json --strict --no-sets", "--strict and --no-sets exclude each other");
  expectUsageError("run a.json --no-sets", "run does not take --no-sets");
  expectUsageError("check-model linear --options '{a'", "--options:1:2: not valid JSON");
  expectUsageError("check-model linear --box '[1,'", "--box:1:4: not valid JSON");
}

TEST(Cli, NumbersOutOfRangeAndSyntaxErrorsNameTheFileLineAndColumn) {
  const std::string big = writeText("big", "{\n  \"system\": {\"x\": [1,\n    1e400]}\n}\n");
  for (const std::string cmd : {"validate ", "run ", "sets "})
    expectUserError(runCli(cmd + big), {big + ":3:5: the number 1e400 is out of range"});
  const std::string syntax = writeText("syntax", "{\n  \"system\": [1,\n}\n");
  expectUserError(runCli("validate " + syntax), {syntax + ":3:1: not valid JSON: syntax error"});
  expectUserError(runCli("validate /nonexistent/h.json"), {"cannot open '/nonexistent/h.json' for reading"});
}

TEST(Cli, NonFiniteEntriesNameTheFileAndPointer) {
  Json q = caseStudy1();
  q["cost"]["Q"][1][1] = "nan";
  const std::string qf = e2e::writeConfig(e2e::scratch("nan-q"), q);
  expectUserError(runCli("validate " + qf), {qf + ": /cost/Q/1/1: expected a finite number, got the string \"nan\""});
  Json x0 = caseStudy1();
  x0["simulation"]["x0"][0] = "-inf";
  const std::string xf = e2e::writeConfig(e2e::scratch("inf-x0"), x0);
  expectUserError(runCli("validate " + xf), {xf + ": /simulation/x0/0: expected a finite number, got \"-inf\""});
  // a disturbance file with a NaN: the run stops before it starts
  const fs::path dir = e2e::scratch("nan-w");
  std::ofstream(dir / "w.csv") << "w1,w2\n0.1,0\nnan,0\n";
  Json w = caseStudy1();
  w["simulation"]["steps"] = 2;
  w["simulation"]["disturbance"] = {{"kind", "file"}, {"file", "w.csv"}};
  const std::string wf = e2e::writeConfig(dir, w);
  expectUserError(runCli("run " + wf + " -o " + (dir / "out").string()), {"w.csv:3: 'nan' is not a finite number"});
}

TEST(Cli, ModelOptionShapeMistakesExitOneWithTheFullPointerNotACrash) {
  Json a = caseStudy1();
  a["system"]["model"] = {{"plugin", "linear"}, {"options", {{"A", {{1, 1}, {0, 1}, {0, 0}}}, {"B", {{0}, {1}, {0}}}}}};
  const std::string af = e2e::writeConfig(e2e::scratch("a32"), a);
  for (const std::string cmd : {"validate ", "run ", "sets "})
    expectUserError(runCli(cmd + af), {af + ": /system/model/options/A: A must be square", "expected a 3x3 matrix, got 3x2"});
  Json b = caseStudy1();
  b["controllers"]["parent-child"]["levels"][0]["model"] = {{"plugin", "linear"},
                                                            {"options", {{"A", {{1, 1}, {0, 1}}}, {"B", {{0}, {1}, {1}}}}}};
  const std::string bf = e2e::writeConfig(e2e::scratch("b31"), b);
  expectUserError(runCli("validate " + bf),
                  {bf + ": /controllers/parent-child/levels/0/model/options/B: expected 2 rows (any number of columns)", "got 3x1"});
  expectUserError(runCli("check-model linear --options '{\"A\": [[1, 1, 0], [0, 1, 0]], \"B\": [[0], [1]]}'"),
                  {"/options/A: A must be square", "expected a 2x2 matrix, got 2x3"});
  expectUserError(runCli("check-model cs2-sine --box '[1, 1, 1]'"), {"--box: expected a vector of size 2, got size 3"});
}

TEST(Cli, HorizonOfAControllerThatIsNoObjectIsAnInputError) {
  Json c = caseStudy1();
  c["controllers"]["tmpc"] = 3;
  expectUserError(runCli("horizon " + e2e::writeConfig(e2e::scratch("horizon"), c) + " --controller tmpc"),
                  {"/controllers/tmpc: expected object, got number"});
}

TEST(Cli, StrictValidateTurnsEveryStartUpWarningIntoAnError) {
  // an example without start-up warnings (certified tubes, hand-over checks shown)
  const Cli clean = runCli("validate --strict " + e2e::example("triple-integrator.json"));
  EXPECT_EQ(clean.rc, 0) << clean.out;
  EXPECT_TRUE(contains(clean.out, "valid; 2 controller(s)")) << clean.out;
  // checkInitialState: x0 outside the region of one controller of the file
  const std::string three = e2e::example("three-level.json");
  const Cli lenient = runCli("validate " + three);
  EXPECT_EQ(lenient.rc, 0) << lenient.out;
  EXPECT_TRUE(contains(lenient.out, "warning: x0 = [20000, 0] is outside the feasible region of parent-child")) << lenient.out;
  // each warning once (stdout and stderr together): validate prints them, the loader does not log them too
  for (const std::string w : {"three-level/parent 1: could not show", "x0 = [20000, 0]"}) {
    size_t n = 0;
    for (size_t p = lenient.out.find(w); p != std::string::npos; p = lenient.out.find(w, p + 1)) ++n;
    EXPECT_EQ(n, 1u) << w << " in\n" << lenient.out;
  }
  const Cli strict = runCli("validate " + three + " --strict");
  // two EP_stability warnings (16 of 22 vertices with the secondary's horizon 10) and x0's
  expectUserError(strict, {three + ": 3 start-up warning(s), errors with --strict:",
                           "\n  x0 = [20000, 0] is outside the feasible region of parent-child",
                           "16 of 22 vertices"});
  EXPECT_FALSE(contains(strict.out, "valid;")) << strict.out;
  // a warning of the set-up itself (Setup::warnings): EP_stability not shown for a nonlinear Child
  expectUserError(runCli("validate --strict " + e2e::example("cs2-nonlinear.json")),
                  {"start-up warning(s), errors with --strict:", "\n  parent-child/parent 1: could not show E subset", "EP_stability"});
}

TEST(Cli, ValidateWithoutSetsChecksTheFileButBuildsNoSet) {
  const std::string cs1 = e2e::example("cs1-linear.json");
  const Cli ok = runCli("validate --no-sets " + cs1, kStdout);
  EXPECT_EQ(ok.rc, 0) << ok.out;
  EXPECT_EQ(ok.out, cs1 + ": valid except for the sets (not built: --no-sets); 2 controller(s): parent-child tmpc\n");
  // the same message as the full validate, file and pointer included
  Json q = caseStudy1();
  q["cost"]["Q"][1][1] = "nan";
  const std::string qf = e2e::writeConfig(e2e::scratch("no-sets-nan"), q);
  const Cli fast = runCli("validate --no-sets " + qf), full = runCli("validate " + qf);
  expectUserError(fast, {qf + ": /cost/Q/1/1: expected a finite number, got the string \"nan\""});
  EXPECT_EQ(fast.out, full.out);
  // a tube too large for the state set is a set error: --no-sets does not see it
  Json t = caseStudy1();
  t["controllers"]["parent-child"]["levels"][1]["tube"] = {{"designer", "box"}, {"options", {{"half_widths", {6000, 1}}}}};
  const std::string tf = e2e::writeConfig(e2e::scratch("no-sets-tube"), t);
  EXPECT_EQ(runCli("validate --no-sets " + tf).rc, 0);
  expectUserError(runCli("validate " + tf), {"tightened state set X (-) E is empty"});
}

// bench compares controllers that are the same but for their solvers (config::solverVariants), by
// structure, not by name; its ratios go to bench.json.
TEST(Cli, BenchComparesControllersThatDifferOnlyInTheirSolvers) {
  const Json cs2 = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/bench/cs2-solvers.json");
  const auto pairs = config::solverVariants(cs2);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], std::make_pair(std::string("parent-child"), std::string("parent-child-ipopt")));
  EXPECT_EQ(pairs[1], std::make_pair(std::string("tmpc-extended"), std::string("tmpc-extended-ipopt")));
  Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/point-mass-2d.json");
  c["simulation"]["steps"] = 10;
  c["controllers"]["tmpc-ipm"] = c["controllers"]["tmpc"];
  c["controllers"]["tmpc-ipm"]["solver"] = {{"plugin", "sparse-ipm"}};
  const fs::path dir = e2e::scratch("bench-variants");
  std::ofstream(dir / "pm.json") << c.dump(2);
  const Cli r = runCli("bench " + (dir / "pm.json").string() + " --repeat 1 -o " + (dir / "out").string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "tmpc-ipm / tmpc (the same but for the solvers)")) << r.out;
  const Json b = json::readFile((dir / "out" / "bench.json").string());
  EXPECT_TRUE(b["ratios"].contains("tmpc-ipm/tmpc")) << b["ratios"].dump();
  EXPECT_FALSE(b["ratios"].contains("tmpc-ipm/parent-child"));  // the stack differs in more than its solvers
}

// A run that ends before the last phase says why: case study 1 with the Parent's target 200 away
// from the Child's (outside r (+) E_P) never hands over, and the note gives both distances, on the
// terminal and in summary.json; the example itself reaches the secondary and has no note.
TEST(Cli, ARunThatNeverHandsOverSaysWhyAndTheExampleDoesNot) {
  Json c = caseStudy1();
  c["controllers"]["parent-child"]["levels"][0]["target"] = {200, 0};
  const fs::path dir = e2e::scratch("phase-note");
  std::ofstream(dir / "far.json") << c.dump(2);
  const Cli r = runCli("run " + (dir / "far.json").string() + " --controller parent-child -o " + (dir / "far").string(), kStdout);
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "note: parent-child: the run ended with parent-child/parent 1 active (no hand-over to the secondary)")) << r.out;
  const std::string note = json::readFile((dir / "far" / "parent-child" / "summary.json").string())["phase_note"].get<std::string>();
  EXPECT_TRUE(contains(note, "the target of parent-child/child lies 123.2 outside that set")) << note;
  EXPECT_TRUE(json::readFile((dir / "far" / "parent-child" / "summary.json").string())["phase_switch_steps"].empty());
  const Cli ok = runCli("run " + e2e::example("cs1-linear.json") + " --controller parent-child -o " + (dir / "ok").string(), kStdout);
  ASSERT_EQ(ok.rc, 0) << ok.out;
  EXPECT_FALSE(contains(ok.out, "note:")) << ok.out;
  EXPECT_EQ(json::readFile((dir / "ok" / "parent-child" / "summary.json").string())["phase_note"].get<std::string>(), "");
}
