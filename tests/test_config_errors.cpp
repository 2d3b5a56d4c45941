// Unit: framework/config/hierarchy -- every invalid hierarchy gets its own error and JSON pointer;
// checkHierarchy (the checks without the sets) reports the same error as loadSetup.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "config/hierarchy.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using json::Json;

namespace {
Json base() { return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs1-linear.json"); }

// Returns "pointer | message" of the error loadSetup raises.
std::string errorOf(const Json& cfg) {
  try {
    config::loadSetup(cfg, "");
  } catch (const pcmpc::ConfigError& e) {
    return e.pointer() + " | " + e.what();
  } catch (const std::exception& e) {
    return std::string("(no pointer) | ") + e.what();
  }
  return "<no error>";
}
// The same for checkHierarchy (the checks without the sets).
std::string fastErrorOf(const Json& cfg, const std::string& baseDirectory = "") {
  try {
    config::checkHierarchy(cfg, baseDirectory);
  } catch (const pcmpc::ConfigError& e) {
    return e.pointer() + " | " + e.what();
  } catch (const std::exception& e) {
    return std::string("(no pointer) | ") + e.what();
  }
  return "<no error>";
}
void expectError(const Json& cfg, const std::string& pointer, const std::string& fragment) {
  const std::string e = errorOf(cfg);
  EXPECT_EQ(e.substr(0, e.find(" | ")), pointer) << e;
  EXPECT_NE(e.find(fragment), std::string::npos) << e;
}
}  // namespace

TEST(ConfigErrors, TheExampleIsValid) { EXPECT_EQ(errorOf(base()), "<no error>"); }

TEST(ConfigErrors, WrongMatrixShape) {
  Json c = base();
  c["controllers"]["tmpc"]["ancillary"]["K"] = {{-0.2, -0.7, 0.1}};
  expectError(c, "/controllers/tmpc/ancillary/K", "expected a 1x2 matrix, got 1x3");
}

TEST(ConfigErrors, CostQMustBeSymmetricPositiveSemidefinite) {
  Json c = base();
  c["cost"]["Q"] = {{-1, 0}, {0, 1}};
  expectError(c, "/cost/Q", "Q must be positive semidefinite (its smallest eigenvalue is -1.000000)");
  c["cost"]["Q"] = {{1, 0.5}, {0, 1}};
  expectError(c, "/cost/Q", "Q must be symmetric");
  c["cost"]["Q"] = {{1, 0}, {0, 0}};  // semidefinite is allowed
  EXPECT_EQ(errorOf(c), "<no error>");
}

TEST(ConfigErrors, MissingKey) {
  Json c = base();
  c["system"].erase("input_bounds");
  expectError(c, "/system/input_bounds", "required key is missing");
}

TEST(ConfigErrors, UnknownKey) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][0]["horizn"] = 3;
  expectError(c, "/controllers/parent-child/levels/0/horizn", "unknown key");
}

TEST(ConfigErrors, UnknownPluginListsThePathsTried) {
  Json c = base();
  c["controllers"]["tmpc"]["solver"]["plugin"] = "no-such-solver";
  const std::string e = errorOf(c);
  EXPECT_NE(e.find("qp_solver plugin 'no-such-solver' not found; searched:"), std::string::npos) << e;
  EXPECT_NE(e.find("pcmpc-qp-no-such-solver.so: not found"), std::string::npos) << e;
}

TEST(ConfigErrors, NonStabilisingGainMentionsTheSignConvention) {
  Json c = base();
  c["controllers"]["tmpc"]["ancillary"]["K"] = {{0.2054, 0.7835}};  // MATLAB's sign
  expectError(c, "/controllers/tmpc/ancillary/K", "does not stabilise");
}

TEST(ConfigErrors, UpdatePeriodMustBeBelowHorizonDifference) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][0]["update_every"] = 108;  // 120 - 12
  expectError(c, "/controllers/parent-child/levels/0/update_every", "must be below N_parent - N_child");
}

TEST(ConfigErrors, EmptyTightenedSet) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][1]["tube"] = {{"designer", "box"}, {"options", {{"half_widths", {6000, 1}}}}};
  expectError(c, "/controllers/parent-child/levels/1/tube", "tightened state set X (-) E is empty");
}

TEST(ConfigErrors, PluginOptionsViolatingTheSchema) {
  Json c = base();
  c["controllers"]["tmpc"]["tube"]["options"]["epsilon"] = -1;
  expectError(c, "/controllers/tmpc/tube/options/epsilon", "must be > 0");
}

TEST(ConfigErrors, LevelsMustEndWithTheChild) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][1]["role"] = "parent";
  expectError(c, "/controllers/parent-child/levels/1/role", "expected \"child\"");
}

TEST(ConfigErrors, TargetThatIsNoSteadyState) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][0]["target"] = {40, 1};
  expectError(c, "/controllers/parent-child/levels/0/target", "not a steady state");
}

TEST(ConfigErrors, ModelSizesThatDisagreeWithTheConfig) {
  Json c = base();
  c["system"]["model"] = {{"plugin", "linear"}, {"options", {{"A", {{1, 1, 0}, {0, 1, 0}, {0, 0, 1}}}, {"B", {{0}, {1}, {0}}}}}};
  expectError(c, "/system/state_bounds/lower", "expected a vector of size 3, got size 2");
  Json d = base();
  d["controllers"]["parent-child"]["levels"][0]["model"] = {{"plugin", "linear"}, {"options", {{"A", {{1}}}, {"B", {{1}}}}}};
  expectError(d, "/controllers/parent-child/levels/0/model", "has 1 states and 1 inputs; the system has 2 and 1");
}

TEST(ConfigErrors, CompensationNeedsAMatchedInputAffineModel) {
  Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/bench/cart-pole-solvers.json");
  const std::string name = c["controllers"].begin().key();
  c["controllers"][name]["ancillary"]["compensate"] = true;
  const std::string e = errorOf(c);
  EXPECT_EQ(e.substr(0, e.find(" | ")), "/controllers/" + name + "/ancillary/compensate") << e;
  EXPECT_NE(e.find("needs"), std::string::npos) << e;
}

TEST(ConfigErrors, NonFiniteEntriesNameTheirPointer) {
  Json q = base();
  q["cost"]["Q"][0][1] = "nan";
  expectError(q, "/cost/Q/0/1", "expected a finite number, got the string \"nan\"");
  Json x0 = base();
  x0["simulation"]["x0"][1] = "inf";
  expectError(x0, "/simulation/x0/1", "\"inf\" is accepted in box bounds only");
  Json w = base();
  w["system"]["disturbance"]["upper"][0] = "inf";  // an unbounded disturbance has no tube
  expectError(w, "/system/disturbance/upper/0", "expected a finite number");
  Json k = base();
  k["controllers"]["tmpc"]["ancillary"]["K"][0][0] = "-inf";
  expectError(k, "/controllers/tmpc/ancillary/K/0/0", "expected a finite number");
  Json bound = base();
  bound["system"]["input_bounds"]["lower"][0] = "NaN";
  expectError(bound, "/system/input_bounds/lower/0", "expected a finite number or \"inf\"/\"-inf\", got \"NaN\"");
  Json target = base();
  target["controllers"]["parent-child"]["levels"][0]["target"] = {nullptr, 0};
  expectError(target, "/controllers/parent-child/levels/0/target/0", "expected a number, got null");
}

TEST(ConfigErrors, IntegersOutOfRangeNameTheirPointer) {
  Json c = base();
  c["controllers"]["tmpc"]["terminal"]["max_iterations"] = 1e300;
  expectError(c, "/controllers/tmpc/terminal/max_iterations", "expected integer, got number");
  Json d = base();
  d["controllers"]["tmpc"]["solver"]["options"] = {{"max_iterations", 5000000000LL}};
  expectError(d, "/controllers/tmpc/solver/options/max_iterations", "must be <= 2147483647");
}

TEST(ConfigErrors, StateBoundsMayBeUnbounded) {
  Json c = base();
  c["system"]["state_bounds"]["upper"] = {"inf", "inf"};
  EXPECT_EQ(errorOf(c), "<no error>");
}

TEST(ConfigErrors, NamesAndUnitsMustMatchTheSizes) {
  Json c = base();
  c["system"]["state_names"] = {"position"};
  expectError(c, "/system/state_names", "expected 2 entries (one per state), got 1");
  c = base();
  c["system"]["input_names"] = {"a", "b"};
  expectError(c, "/system/input_names", "expected 1 entries (one per input), got 2");
  c = base();
  c["system"]["units"] = {{"states", {"m"}}};
  expectError(c, "/system/units/states", "expected 2 entries (one per state), got 1");
  c = base();
  c["system"]["units"] = {{"inputs", {3}}};
  expectError(c, "/system/units/inputs/0", "");
}

TEST(ConfigErrors, UnknownResolveTrigger) {
  Json c = base();
  c["controllers"]["parent-child"]["resolve_trigger"] = "sometimes";
  expectError(c, "/controllers/parent-child/resolve_trigger", "");
}

// a controller's key on a level, a level's key on a stack, a stack's key on a tmpc: an error at
// that key, never ignored
TEST(ConfigErrors, KeysOfAnotherKindOfObjectAreRefusedWhereTheyAre) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][0]["resolve_trigger"] = "paper";
  expectError(c, "/controllers/parent-child/levels/0/resolve_trigger", "unknown key");
  EXPECT_EQ(errorOf(c).find("known keys: type"), std::string::npos) << errorOf(c);  // a level's list has no controller keys
  c = base();
  c["controllers"]["parent-child"]["levels"][1]["secondary"] = Json::object();
  expectError(c, "/controllers/parent-child/levels/1/secondary", "unknown key");
  c = base();
  c["controllers"]["parent-child"]["horizon"] = 20;
  expectError(c, "/controllers/parent-child/horizon", "unknown key");
  c = base();
  c["controllers"]["tmpc"]["secondary"] = {{"horizon", 5}};
  expectError(c, "/controllers/tmpc/secondary", "no secondary");
  c = base();
  c["controllers"]["tmpc"]["resolve_trigger"] = "paper";
  expectError(c, "/controllers/tmpc/resolve_trigger", "belongs to a stack");
  c = base();
  c["controllers"]["tmpc"]["update_every"] = 5;  // (was accepted and ignored)
  expectError(c, "/controllers/tmpc/update_every", "solves at every step");
  c = base();
  c["controllers"]["tmpc"]["role"] = "child";
  expectError(c, "/controllers/tmpc/role", "one level");
  c = base();
  c["controllers"]["tmpc"]["horizn"] = 5;  // a tmpc's known keys are a tmpc's
  expectError(c, "/controllers/tmpc/horizn", "unknown key");
  const std::string m = errorOf(c);
  EXPECT_NE(m.find("horizon"), std::string::npos) << m;
  EXPECT_EQ(m.find("update_every"), std::string::npos) << m;
  EXPECT_EQ(m.find("levels"), std::string::npos) << m;
}

TEST(ConfigErrors, AReferenceToANameNotInTheFileIsAWarning) {
  auto warningsOf = [](const Json& cfg) {
    std::string all;
    for (const auto& w : config::loadSetup(cfg, "").warnings) all += w + "\n";
    return all;
  };
  Json c = base();
  c["reference"] = {{"source", "paper"}, {"ms_per_solve", {{"parent-child/chld", 3.8}}}};
  EXPECT_EQ(errorOf(c), "<no error>");  // (a file derived from an example may drop a named controller)
  std::string w = warningsOf(c);
  EXPECT_NE(w.find("/reference/ms_per_solve/parent-child~1chld: no level named 'parent-child/chld'"), std::string::npos) << w;
  EXPECT_NE(w.find("parent-child/child, parent-child/parent 1, parent-child/secondary, tmpc"), std::string::npos) << w;
  c = base();
  c["reference"] = {{"source", "paper"}, {"ms_per_iteration", {{"tmcp", 8.21}}}};
  w = warningsOf(c);
  EXPECT_NE(w.find("/reference/ms_per_iteration/tmcp: no controller named 'tmcp'"), std::string::npos) << w;
  c = base();
  c["reference"] = {{"source", "paper"}, {"ms_per_iteration", {{"tmpc", 8.21}}}, {"ms_per_solve", {{"parent-child/parent 1", 2.7}}}};
  EXPECT_EQ(warningsOf(c).find("/reference"), std::string::npos) << warningsOf(c);
}

// an asynchronous Parent (DESIGN section 8): where it is allowed, and what it needs
TEST(ConfigErrors, AsynchronousParentsAreRefusedWhereTheArgumentDoesNotHold) {
  const std::string pp = "/controllers/parent-child/levels/0";
  Json c = base();
  c["controllers"]["parent-child"]["levels"][0]["async"] = {{"delay", 7}};  // update_every is 6
  expectError(c, pp + "/async/delay", "at most update_every = 6");
  c = base();
  c["controllers"]["parent-child"]["levels"][1]["async"] = {{"delay", 1}};
  expectError(c, "/controllers/parent-child/levels/1/async", "only a Parent");
  c = base();
  c["controllers"]["tmpc"]["async"] = {{"delay", 1}};
  expectError(c, "/controllers/tmpc/async", "only a Parent");
  c = base();  // the worker solves the Parent's own problem (no fixed z_0): any QP solver
  c["controllers"]["parent-child"]["levels"][0]["async"] = {{"delay", 2}};
  c["controllers"]["parent-child"]["levels"][0]["solver"] = {{"plugin", "sparse-ipm"}};
  EXPECT_EQ(errorOf(c), "<no error>");
  c = base();
  c["controllers"]["parent-child"]["levels"][0]["async"] = {{"delay", 2}};
  c["controllers"]["parent-child"]["resolve_trigger"] = "paper";
  expectError(c, "/controllers/parent-child/resolve_trigger", "tube-exit");
  c = base();
  c["controllers"]["parent-child"]["levels"][0]["async"] = {{"delay", 0}};
  expectError(c, pp + "/async/delay", "");
  c = base();
  c["controllers"]["parent-child"]["levels"][0]["async"] = {{"delay", 2}, {"wait", false}, {"budget_ms", 5}};
  EXPECT_EQ(errorOf(c), "<no error>");
  Json t = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/three-level.json");
  t["controllers"]["three-level"]["levels"][0]["async"] = {{"delay", 1}};
  const std::string e = fastErrorOf(t);
  EXPECT_EQ(e.substr(0, e.find(" | ")), "/controllers/three-level/levels/0/async") << e;
  EXPECT_NE(e.find("bi-level"), std::string::npos) << e;
}

// tube "model_error": the combinations whose bound would not hold are refused at their pointer
TEST(ConfigErrors, ModelErrorTubesRefuseWhatTheirBoundDoesNotCover) {
  const Json cs2 = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs2-nonlinear.json");
  {  // the compensated law's input is not v + K e
    Json c = cs2;
    c["controllers"]["parent-child"]["levels"][1]["tube"]["model_error"] = Json::object();
    expectError(c, "/controllers/parent-child/levels/1/tube/model_error", "do not combine");
  }
  {  // a Parent predicting with a nonlinear model of its own
    Json c = cs2;
    auto& parent = c["controllers"]["parent-child"]["levels"][0];
    parent["model"] = {{"plugin", "cs2-sine"}};
    parent["tube"]["options"].erase("disturbance");
    parent["tube"]["model_error"] = Json::object();
    expectError(c, "/controllers/parent-child/levels/0/tube/model_error", "linear prediction");
  }
  {  // the bound replaces the designer's own disturbance
    Json c = cs2;
    c["controllers"]["parent-child"]["levels"][0]["tube"]["model_error"] = Json::object();
    expectError(c, "/controllers/parent-child/levels/0/tube/options/disturbance", "remove this one");
  }
  {  // no samples is no bound
    Json c = cs2;
    c["controllers"]["tmpc-robust"]["tube"]["model_error"] = {{"samples", 0}};
    expectError(c, "/controllers/tmpc-robust/tube/model_error/samples", "");
  }
}

// The cart-pole over |theta| <= 0.5: the Jacobian moves too far for the tube to absorb its own
// model error; the message gives the tube, the state box and the bound reached.
TEST(ConfigErrors, ModelErrorThatOutgrowsTheStateSetSaysTheSizes) {
  Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cart-pole.json");
  c["controllers"].erase("parent-child");
  c["system"]["state_bounds"] = {{"lower", {-5, -0.5, -2, -2}}, {"upper", {5, 0.5, 2, 2}}};
  expectError(c, "/controllers/tmpc/tube/model_error", "outgrows the state set");
  EXPECT_NE(errorOf(c).find("model-error box half-widths"), std::string::npos) << errorOf(c);
}

TEST(ConfigErrors, HalfWidthsMustBeNonNegative) {
  Json c = base();
  c["controllers"]["parent-child"]["levels"][0]["state_set"] = {{"half_widths", {100, -1}}};
  expectError(c, "/controllers/parent-child/levels/0/state_set/half_widths/1", "a half width must be >= 0, got -1");
  c = base();
  c["controllers"]["tmpc"]["terminal"] = {{"set", "box"}, {"half_widths", {-0.5, 1}}};
  expectError(c, "/controllers/tmpc/terminal/half_widths/0", "a half width must be >= 0, got -0.5");
}

TEST(ConfigErrors, ALowerBoundOfPlusInfinityIsNoUnboundedCoordinate) {
  Json c = base();
  c["system"]["state_bounds"]["lower"][0] = "inf";
  expectError(c, "/system/state_bounds/lower/0", "a lower bound may be \"-inf\", not \"inf\"");
  c = base();
  c["system"]["input_bounds"]["upper"][0] = "-inf";
  expectError(c, "/system/input_bounds/upper/0", "an upper bound may be \"inf\", not \"-inf\"");
}

TEST(ConfigErrors, LqrDesignsThatFailNameTheirPointer) {
  Json c = base();
  c["controllers"]["tmpc"]["ancillary"] = {{"lqr", {{"Q", {{1, 0}, {0, 1}}}, {"R", {{-1}}}}}};
  expectError(c, "/controllers/tmpc/ancillary/lqr/R", "R must be symmetric positive definite");
  c = base();  // Q = 0: the double integrator's modes on the unit circle are not detectable
  c["controllers"]["tmpc"]["ancillary"] = {{"lqr", {{"Q", {{0, 0}, {0, 0}}}, {"R", {{1}}}}}};
  expectError(c, "/controllers/tmpc/ancillary/lqr", "the ancillary gain: the LQR design failed");
}

TEST(ConfigErrors, MistypedValuesWhereTheLoaderLooksInsideAreErrorsNotCrashes) {
  // each one threw a JSON library exception (found reading the loader for fuzz_validate; the inputs
  // are in tests/fuzz/regressions/)
  Json role = base();
  role["controllers"]["parent-child"]["levels"][0]["role"] = 5;
  expectError(role, "/controllers/parent-child/levels/0/role", "expected one of");
  Json terminal = base();
  terminal["controllers"]["parent-child"]["secondary"] = {{"terminal", 5}};
  expectError(terminal, "/controllers/parent-child/secondary/terminal", "expected object, got integer");
  Json gain = base();
  gain["controllers"]["tmpc"]["terminal"]["gain"] = {{"lqr", 5}};
  expectError(gain, "/controllers/tmpc/terminal/gain/lqr", "expected object, got integer");
}

// Bad files, one mistake each: checkHierarchy reports exactly loadSetup's error (pointer and
// message), in microseconds instead of seconds.
TEST(ConfigErrors, TheCheckWithoutSetsReportsTheSameErrorAsTheFullLoad) {
  using Edit = std::function<void(Json&)>;
  const std::vector<std::pair<std::string, Edit>> bad = {
      {"shape of K", [](Json& c) { c["controllers"]["tmpc"]["ancillary"]["K"] = {{-0.2, -0.7, 0.1}}; }},
      {"missing key", [](Json& c) { c["system"].erase("input_bounds"); }},
      {"unknown key", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["horizn"] = 3; }},
      {"unknown solver plugin", [](Json& c) { c["controllers"]["tmpc"]["solver"]["plugin"] = "no-such-solver"; }},
      {"unknown tube designer", [](Json& c) { c["controllers"]["tmpc"]["tube"]["designer"] = "no-such-designer"; }},
      {"non-stabilising K", [](Json& c) { c["controllers"]["tmpc"]["ancillary"]["K"] = {{0.2054, 0.7835}}; }},
      {"update period", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["update_every"] = 108; }},
      {"update periods nest",
       [](Json& c) {
         c["controllers"]["parent-child"]["levels"][1]["update_every"] = 2;
         c["controllers"]["parent-child"]["levels"][0]["update_every"] = 3;
       }},
      {"tube options schema", [](Json& c) { c["controllers"]["tmpc"]["tube"]["options"]["epsilon"] = -1; }},
      {"solver options schema", [](Json& c) { c["controllers"]["tmpc"]["solver"]["options"] = {{"max_iterations", 5000000000LL}}; }},
      {"role", [](Json& c) { c["controllers"]["parent-child"]["levels"][1]["role"] = "parent"; }},
      {"target", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["target"] = {40, 1}; }},
      {"model size", [](Json& c) {
         c["system"]["model"] = {{"plugin", "linear"}, {"options", {{"A", {{1, 1, 0}, {0, 1, 0}, {0, 0, 1}}}, {"B", {{0}, {1}, {0}}}}}};
       }},
      {"level model size",
       [](Json& c) {
         c["controllers"]["parent-child"]["levels"][0]["model"] = {{"plugin", "linear"}, {"options", {{"A", {{1}}}, {"B", {{1}}}}}};
       }},
      {"model options", [](Json& c) { c["system"]["model"] = {{"plugin", "linear"}, {"options", {{"A", {{1, 1}, {0, 1}, {0, 0}}}, {"B", {{0}, {1}}}}}}; }},
      {"NaN in Q", [](Json& c) { c["cost"]["Q"][0][1] = "nan"; }},
      {"inf in x0", [](Json& c) { c["simulation"]["x0"][1] = "inf"; }},
      {"x0 outside the bounds", [](Json& c) { c["simulation"]["x0"][0] = -1000; }},
      {"lower > upper", [](Json& c) { c["system"]["input_bounds"]["lower"][0] = 100; }},
      {"R not positive definite", [](Json& c) { c["cost"]["R"] = {{0}}; }},
      {"null in a target", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["target"] = {nullptr, 0}; }},
      {"horizon too long", [](Json& c) { c["controllers"]["tmpc"]["horizon"] = 1001; }},
      {"blocking", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["blocking"] = 0; }},
      {"steps", [](Json& c) { c["simulation"]["steps"] = 0; }},
      {"max_iterations", [](Json& c) { c["controllers"]["tmpc"]["terminal"]["max_iterations"] = 1e300; }},
      {"state names", [](Json& c) { c["system"]["state_names"] = {"position"}; }},
      {"units", [](Json& c) { c["system"]["units"] = {{"inputs", {3}}}; }},
      {"resolve trigger", [](Json& c) { c["controllers"]["parent-child"]["resolve_trigger"] = "sometimes"; }},
      {"secondary key", [](Json& c) { c["controllers"]["parent-child"]["secondary"] = {{"blocking", 2}}; }},
      {"tmpc with levels", [](Json& c) { c["controllers"]["tmpc"]["levels"] = Json::array(); }},
      {"top level without terminal set", [](Json& c) { c["controllers"]["tmpc"]["terminal"]["set"] = "none"; }},
      {"box terminal set without half widths", [](Json& c) { c["controllers"]["tmpc"]["terminal"] = {{"set", "box"}}; }},
      {"terminal cost shape", [](Json& c) { c["controllers"]["tmpc"]["terminal"]["cost"] = {{1}}; }},
      {"terminal gain", [](Json& c) { c["controllers"]["tmpc"]["terminal"]["gain"] = "pole-placement"; }},
      {"disturbance file", [](Json& c) { c["simulation"]["disturbance"] = {{"kind", "file"}}; }},
      {"negative half width", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["input_set"] = {{"half_widths", {-1}}}; }},
      {"lower bound +inf", [](Json& c) { c["system"]["state_bounds"]["lower"][1] = "inf"; }},
      {"role not a string", [](Json& c) { c["controllers"]["parent-child"]["levels"][0]["role"] = 5; }},
      {"secondary terminal not an object", [](Json& c) { c["controllers"]["parent-child"]["secondary"] = {{"terminal", 5}}; }},
      {"terminal gain lqr not an object", [](Json& c) { c["controllers"]["tmpc"]["terminal"]["gain"] = {{"lqr", 5}}; }},
      {"failing LQR", [](Json& c) { c["controllers"]["tmpc"]["ancillary"] = {{"lqr", {{"Q", {{1, 0}, {0, 1}}}, {"R", {{-1}}}}}}; }},
      {"no controller", [](Json& c) { c["controllers"] = Json::object(); }},
  };
  for (const auto& [what, edit] : bad) {
    Json c = base();
    edit(c);
    const std::string fast = fastErrorOf(c);
    EXPECT_NE(fast, "<no error>") << what;
    EXPECT_NE(fast.rfind("(no pointer)", 0), 0u) << what << ": " << fast;  // every error names its pointer
    EXPECT_EQ(fast, errorOf(c)) << what;
  }
}

TEST(ConfigErrors, TheCheckWithoutSetsAcceptsEveryExample) {
  const std::filesystem::path dir = std::filesystem::path(PCMPC_SOURCE_DIR) / "examples";
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    ++files;
    const Json c = json::readFile(e.path().string());
    EXPECT_EQ(fastErrorOf(c, dir.string()), "<no error>") << e.path();
    std::vector<std::string> names;
    for (auto it = c["controllers"].begin(); it != c["controllers"].end(); ++it) names.push_back(it.key());
    EXPECT_EQ(config::checkHierarchy(c, dir.string()).controllers, names) << e.path();
  }
  EXPECT_GE(files, 6);
}

TEST(ConfigErrors, TheCheckWithoutSetsLeavesTheDesignsToTheFullLoad) {
  Json c = base();  // a Parent tube too large for the state set: found by tightening only
  c["controllers"]["parent-child"]["levels"][1]["tube"] = {{"designer", "box"}, {"options", {{"half_widths", {6000, 1}}}}};
  EXPECT_EQ(fastErrorOf(c), "<no error>");
  EXPECT_NE(errorOf(c).find("tightened state set X (-) E is empty"), std::string::npos);
  c = base();  // an LQR design (a Riccati equation) that fails
  c["controllers"]["tmpc"]["ancillary"] = {{"lqr", {{"Q", {{0, 0}, {0, 0}}}, {"R", {{1}}}}}};
  EXPECT_EQ(fastErrorOf(c), "<no error>");
  EXPECT_NE(errorOf(c).find("the LQR design failed"), std::string::npos);
  const config::CheckResult r = config::checkHierarchy(base(), "");
  EXPECT_EQ(r.nx, 2);
  EXPECT_EQ(r.nu, 1);
  EXPECT_EQ(r.controllers, (std::vector<std::string>{"parent-child", "tmpc"}));
}

TEST(ConfigErrors, TheAutoQpSolverTakesNoOptions) {
  Json c = base();
  c["controllers"]["tmpc"]["solver"] = Json{{"plugin", "auto"}, {"options", {{"tolerance", 1e-9}}}};
  expectError(c, "/controllers/tmpc/solver/options", "\"auto\" takes no options");
  Json d = base();
  d["controllers"]["tmpc"]["solver"] = Json{{"plugin", "sparse-ipm"}, {"options", {{"gap_tolerance", -1}}}};
  expectError(d, "/controllers/tmpc/solver/options/gap_tolerance", "must be > 0");
}

TEST(ConfigErrors, ASteadyInputOutsideTheTightenedInputSetIsNamed) {
  // found by fuzz_config: inputs in [-2, 5] leave the Parent's tightened input set [0.36, 2.64]
  // without v_ss = 0; its max-invariant terminal set is empty (GLPK aborted on the way, before)
  const Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/tests/fuzz/regressions/glpk-assertion-in-the-terminal-set.json");
  EXPECT_EQ(fastErrorOf(c), "<no error>");
  expectError(c, "/controllers/pc/levels/0/terminal", "the steady input at the target, [0], lies outside the level's tightened input set");
}
