// Unit: the options of the model plugins (models/*, tests/plugins/faulty_model.cpp) -- every
// wrong shape, type or entry is a ConfigError at the full JSON pointer of the option, wherever
// the model sits in a hierarchy file (the system, a level, a tmpc controller), with both shapes.
#include <gtest/gtest.h>

#include <limits>
#include <set>

#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using json::Json;

namespace {

const std::string kSystem = "/system/model/options";

plugin::Registry registry() { return plugin::Registry({PCMPC_FAULT_PLUGIN_DIR}); }

// Every model plugin the tests can load: the built-in ones and the test plugin "faulty".
std::vector<plugin::PluginDescription> modelPlugins() {
  std::vector<plugin::PluginDescription> out;
  for (const auto& d : registry().list())
    if (d.family == plugin::Family::Model) out.push_back(d);
  return out;
}

// Options a plugin accepts, so that one key at a time can be made wrong.
Json validOptions(const std::string& plugin) {
  if (plugin == "linear") return {{"A", {{1, 1}, {0, 1}}}, {"B", {{0}, {1}}}};
  return Json::object();
}

struct Failure {
  bool thrown = false, configError = false;
  std::string pointer, what;
};

// What creating model `plugin` with `options` at `pointer` throws.
Failure createError(const std::string& plugin, const Json& options, const std::string& pointer = kSystem) {
  Failure f;
  try {
    registry().create<model::Model>(plugin, options, pointer);
  } catch (const pcmpc::ConfigError& e) {
    f = {true, true, e.pointer(), e.what()};
  } catch (const Error& e) {
    f = {true, false, "", e.what()};
  }
  return f;
}

// What building the hierarchy throws (its plugin_paths, the test plugin's folder, allowed).
Failure loadError(const Json& cfg) {
  Failure f;
  try {
    config::LoadOptions o;
    o.allowFilePluginPaths = true;
    config::loadSetup(cfg, "", {}, o);
  } catch (const pcmpc::ConfigError& e) {
    f = {true, true, e.pointer(), e.what()};
  } catch (const Error& e) {
    f = {true, false, "", e.what()};
  }
  return f;
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// Asserts a ConfigError at `pointer` whose message starts with the pointer and holds every fragment.
void expectAt(const Failure& f, const std::string& pointer, std::initializer_list<std::string> fragments) {
  ASSERT_TRUE(f.thrown) << "no error, expected one at " << pointer;
  ASSERT_TRUE(f.configError) << f.what;
  EXPECT_EQ(f.pointer, pointer) << f.what;
  EXPECT_EQ(f.what.rfind(pointer + ": ", 0), 0u) << f.what;
  for (const auto& frag : fragments) EXPECT_TRUE(has(f.what, frag)) << "'" << frag << "' missing in: " << f.what;
}

Json linear(const Json& A, const Json& B) { return {{"A", A}, {"B", B}}; }

Json caseStudy1() { return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs1-linear.json"); }

}  // namespace

TEST(ModelOptions, EveryModelPluginIsCoveredAndOnlyLinearTakesMatrices) {
  std::set<std::string> names;
  for (const auto& d : modelPlugins()) {
    names.insert(d.name);
    EXPECT_FALSE(createError(d.name, validOptions(d.name)).thrown) << d.name << ": add valid options to validOptions()";
    // options that are arrays (matrices, vectors) need their own shape tests below
    const Json props = d.optionsSchema.value("properties", Json::object());
    for (auto it = props.begin(); it != props.end(); ++it)
      if (it.value().value("type", "") == "array") {
        EXPECT_EQ(d.name, "linear") << d.name << "/" << it.key() << " has no shape test";
      }
  }
  for (const char* n : {"linear", "double-integrator", "cs2-sine", "cart-pole", "faulty"}) EXPECT_TRUE(names.count(n)) << n;
}

TEST(ModelOptions, ScalarOptionsOfEveryPluginRejectArraysStringsAndNullWithTheFullPointer) {
  std::set<std::string> tested;
  for (const auto& d : modelPlugins()) {
    const Json props = d.optionsSchema.value("properties", Json::object());
    for (auto it = props.begin(); it != props.end(); ++it) {
      const Json& prop = it.value();
      const std::string type = prop.value("type", "");
      if (type == "array" || (type.empty() && !prop.contains("enum"))) continue;  // matrices: the linear tests below
      SCOPED_TRACE(d.name + " option " + it.key());
      const std::string at = kSystem + "/" + it.key();
      tested.insert(d.name + "/" + it.key());
      for (const Json& wrong : {Json::array({1, 2}), Json("1.5x"), Json(nullptr), Json::object()}) {
        Json o = validOptions(d.name);
        o[it.key()] = wrong;
        const Failure f = createError(d.name, o);
        if (!type.empty())
          expectAt(f, at, {"expected " + type, std::string("got ") + wrong.type_name()});
        else
          expectAt(f, at, {"expected one of", "got " + wrong.dump()});
      }
    }
  }
  for (const char* o : {"linear/Ts", "double-integrator/exact", "cs2-sine/linear_part", "cart-pole/integrator", "cart-pole/substeps",
                        "faulty/fault"})
    EXPECT_TRUE(tested.count(o)) << o;
}

TEST(ModelOptions, LinearNonSquareANamesBothShapes) {
  expectAt(createError("linear", linear({{1, 1}, {0, 1}, {0, 0}}, {{0}, {1}, {0}})), kSystem + "/A",
           {"must be square", "expected a 3x3 matrix", "got 3x2"});
  expectAt(createError("linear", linear({{1, 1, 0}, {0, 1, 0}}, {{0}, {1}})), kSystem + "/A",
           {"must be square", "expected a 2x2 matrix", "got 2x3"});
  expectAt(createError("linear", linear({1, 2}, {{0}})), kSystem + "/A", {"expected a 1x1 matrix", "got 1x2"});  // a flat array is one row
}

TEST(ModelOptions, LinearBWithTheWrongRowCountNamesBothShapes) {
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {{0}, {1}, {2}})), kSystem + "/B", {"expected 2 rows (any number of columns)", "got 3x1"});
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {{0, 1}})), kSystem + "/B", {"expected 2 rows (any number of columns)", "got 1x2"});  // a flat array is one row
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {Json::array(), Json::array()})), kSystem + "/B",
           {"at least one column", "got 2x0"});
}

TEST(ModelOptions, LinearRaggedOrEmptyMatricesNameTheRow) {
  expectAt(createError("linear", linear({{1, 1}, {0}}, {{0}, {1}})), kSystem + "/A/1", {"row of 2 numbers", "got 1 entries"});
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {{0}, 1})), kSystem + "/B/1", {"row of 1 numbers", "got integer"});
  expectAt(createError("linear", linear(Json::array(), {{0}})), kSystem + "/A", {"got an empty array"});
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, "B")), kSystem + "/B", {"expected array, got string"});
}

TEST(ModelOptions, LinearNonNumericAndNonFiniteEntriesNameTheEntry) {
  expectAt(createError("linear", linear({{1, "x"}, {0, 1}}, {{0}, {1}})), kSystem + "/A/0/1", {"finite number", "\"x\""});
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {{0}, {"nan"}})), kSystem + "/B/1/0", {"finite number", "\"nan\""});
  expectAt(createError("linear", linear({{1, 1}, {"inf", 1}}, {{0}, {1}})), kSystem + "/A/1/0", {"finite number", "\"inf\""});
  expectAt(createError("linear", linear({{1, 1}, {0, nullptr}}, {{0}, {1}})), kSystem + "/A/1/1", {"expected a number, got null"});
  expectAt(createError("linear", linear({{1, 1}, {0, true}}, {{0}, {1}})), kSystem + "/A/1/1", {"expected a number, got boolean"});
  // a double that is not finite (only possible through the C++ API: JSON has no NaN)
  expectAt(createError("linear", linear({{1, std::numeric_limits<double>::quiet_NaN()}, {0, 1}}, {{0}, {1}})), kSystem + "/A/0/1",
           {"expected a finite number"});
}

TEST(ModelOptions, PointersArePrefixedWithWhereTheOptionsAre) {
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {{0}, {1}, {2}}), ""), "/B", {"got 3x1"});
  expectAt(createError("linear", linear({{1, 1}, {0, 1}}, {{0}, {1}, {2}}), "/x/options"), "/x/options/B", {"got 3x1"});
}

TEST(ModelOptions, SystemAndLevelModelsInAHierarchyFileNameTheirFullPointer) {
  Json sys = caseStudy1();
  sys["system"]["model"] = {{"plugin", "linear"}, {"options", linear({{1, 1}, {0, 1}, {0, 0}}, {{0}, {1}})}};
  expectAt(loadError(sys), "/system/model/options/A", {"expected a 3x3 matrix", "got 3x2"});

  Json level = caseStudy1();
  level["controllers"]["parent-child"]["levels"][0]["model"] = {{"plugin", "linear"}, {"options", linear({{1, 1}, {0, 1}}, {{0}, {1}, {1}})}};
  expectAt(loadError(level), "/controllers/parent-child/levels/0/model/options/B", {"expected 2 rows (any number of columns)", "got 3x1"});

  Json child = caseStudy1();
  child["controllers"]["parent-child"]["levels"][1]["model"] = {{"plugin", "linear"}, {"options", linear({{1, 1, 0}, {0, 1, 0}}, {{0}, {1}})}};
  expectAt(loadError(child), "/controllers/parent-child/levels/1/model/options/A", {"expected a 2x2 matrix", "got 2x3"});

  Json tmpc = caseStudy1();
  tmpc["controllers"]["tmpc"]["model"] = {{"plugin", "cs2-sine"}, {"options", {{"a", {1, 2}}}}};
  expectAt(loadError(tmpc), "/controllers/tmpc/model/options/a", {"expected number, got array"});
}

TEST(ModelOptions, VectorsOfTheWrongLengthForEveryPluginNameBothSizes) {
  for (const auto& d : modelPlugins()) {
    SCOPED_TRACE(d.name);
    const auto m = registry().create<model::Model>(d.name, validOptions(d.name));
    const long n = m->nx(), nu = m->nu();
    auto filled = [](long size, double v) { return Json(std::vector<double>(static_cast<size_t>(size), v)); };
    auto identity = [&](long size) {
      Json rows = Json::array();
      for (long i = 0; i < size; ++i) {
        Json r = filled(size, 0);
        r[static_cast<size_t>(i)] = 1;
        rows.push_back(r);
      }
      return rows;
    };
    auto with = [&](const Json& bounds, const Json& inputs, const Json& x0) {
      Json c = caseStudy1();
      c["cost"] = {{"Q", identity(n)}, {"R", identity(nu)}};
      c["plugin_paths"] = {PCMPC_FAULT_PLUGIN_DIR};
      c["system"]["model"] = {{"plugin", d.name}, {"options", validOptions(d.name)}};
      c["system"]["state_bounds"] = bounds;
      c["system"]["input_bounds"] = inputs;
      c["system"].erase("disturbance");
      c["simulation"]["x0"] = x0;
      return c;
    };
    const Json box = {{"lower", filled(n, -1)}, {"upper", filled(n, 1)}}, ubox = {{"lower", filled(nu, -1)}, {"upper", filled(nu, 1)}};
    const std::string want = "expected a vector of size " + std::to_string(n) + ", got size " + std::to_string(n + 1);
    expectAt(loadError(with({{"lower", filled(n + 1, -1)}, {"upper", filled(n, 1)}}, ubox, filled(n, 0))), "/system/state_bounds/lower", {want});
    expectAt(loadError(with(box, {{"lower", filled(nu, -1)}, {"upper", filled(nu + 1, 1)}}, filled(n, 0))), "/system/input_bounds/upper",
             {"expected a vector of size " + std::to_string(nu) + ", got size " + std::to_string(nu + 1)});
    expectAt(loadError(with(box, ubox, filled(n + 1, 0))), "/simulation/x0", {want});
  }
}
