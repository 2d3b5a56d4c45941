// Unit: framework/plugin/options -- a plugin's options declared once: the schema the registry
// validates with, the defaults it fills, and the typed struct the plugin gets, all from one list;
// and every built-in plugin's options documented (docs/plugin-options.md is generated from them).
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "cli_helpers.hpp"
#include "json/json.hpp"
#include "plugin/options.hpp"
#include "plugin/registry.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using Json = nlohmann::json;

namespace {
enum class Method { Fast, Careful };
struct Options {
  double tolerance;
  int iterations;
  long cap;
  bool verbose;
  Method method;
  std::optional<Eigen::VectorXd> widths;
  std::optional<Eigen::MatrixXd> directions;
  std::optional<plugin::BoxOption> disturbance;
};

const plugin::OptionList<Options>& options() {
  static const plugin::OptionList<Options> list =
      plugin::OptionList<Options>()
          .number("tolerance", &Options::tolerance, 1e-6, "stop below this", plugin::above(0))
          .integer("iterations", &Options::iterations, 50, "at most this many", plugin::between(1, 100))
          .integer("cap", &Options::cap, 20000L, "a long count", plugin::atLeast(4))
          .flag("verbose", &Options::verbose, false, "talk")
          .choice<Method>("method", &Options::method, {{"fast", Method::Fast}, {"careful", Method::Careful}}, "careful", "how")
          .vector("widths", &Options::widths, "half widths", true)
          .matrix("directions", &Options::directions, "facet normals")
          .box("disturbance", &Options::disturbance, "a box");
  return list;
}

// validate + defaults + read, as the registry and the registration macros do
Options readAs(const Json& given) {
  const Json& schema = options().schemaJson();
  json::validate(given, schema, "/solver/options");
  return options().read(json::applyDefaults(given, schema));
}

std::string pointerOf(const Json& given) {
  try {
    readAs(given);
  } catch (const ConfigError& e) {
    return e.pointer();
  }
  return "<valid>";
}
}  // namespace

TEST(PluginOptions, DefaultsTypesAndChoicesComeFromTheOneDeclaration) {
  const Options o = readAs({{"widths", {1, 2}}});
  EXPECT_EQ(o.tolerance, 1e-6);
  EXPECT_EQ(o.iterations, 50);
  EXPECT_EQ(o.cap, 20000L);
  EXPECT_FALSE(o.verbose);
  EXPECT_EQ(o.method, Method::Careful);
  ASSERT_TRUE(o.widths);
  EXPECT_EQ(*o.widths, (Eigen::VectorXd(2) << 1, 2).finished());
  EXPECT_FALSE(o.directions);
  EXPECT_FALSE(o.disturbance);
  const Options p = readAs({{"widths", {3}}, {"method", "fast"}, {"verbose", true}, {"directions", {{1, 0}, {0, 1}}},
                            {"disturbance", {{"lower", {-1, -2}}, {"upper", {1, 2}}}}});
  EXPECT_EQ(p.method, Method::Fast);
  EXPECT_TRUE(p.verbose);
  EXPECT_EQ(*p.directions, Eigen::MatrixXd::Identity(2, 2));
  EXPECT_EQ(p.disturbance->upper, (Eigen::VectorXd(2) << 1, 2).finished());
  // the schema the registry checks: a closed object with the declared keys, defaults and bounds
  const Json& s = options().schemaJson();
  EXPECT_EQ(s["additionalProperties"], false);
  EXPECT_EQ(s["required"], Json::array({"widths"}));
  EXPECT_EQ(s["properties"]["iterations"]["minimum"], 1);
  EXPECT_EQ(s["properties"]["iterations"]["maximum"], 100);
  EXPECT_EQ(s["properties"]["tolerance"]["exclusiveMinimum"], 0);
  EXPECT_EQ(s["properties"]["method"]["enum"], Json::array({"fast", "careful"}));
  EXPECT_EQ(Json::parse(options().schema()), s);
  // C++ users get the same defaults without JSON
  EXPECT_EQ(options().defaults().iterations, 50);
}

TEST(PluginOptions, BadOptionsNameTheirPointer) {
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"tolerance", 0}}), "/solver/options/tolerance");  // exclusive minimum
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"iterations", 101}}), "/solver/options/iterations");
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"iterations", 2.5}}), "/solver/options/iterations");
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"method", "slow"}}), "/solver/options/method");
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"tolerence", 1}}), "/solver/options/tolerence");  // unknown key
  EXPECT_EQ(pointerOf(Json::object()), "/solver/options/widths");                          // required
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"disturbance", {{"lower", {1}}}}}), "/solver/options/disturbance/upper");
  // entries are read by the typed reads: their pointers are relative to the options (the registry
  // puts the options' place in front)
  EXPECT_EQ(pointerOf({{"widths", {1, "x"}}}), "/widths/1");
  EXPECT_EQ(pointerOf({{"widths", {1}}, {"directions", {{1, 0}, {1}}}}), "/directions/1");
  EXPECT_EQ(sizedAt(Eigen::VectorXd::Ones(2), "/widths", 2).size(), 2);
  try {
    sizedAt(Eigen::VectorXd::Ones(2), "/widths", 3);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "/widths: expected a vector of size 3, got size 2");
  }
}

TEST(PluginOptions, EveryBuiltInOptionHasATypeADefaultOrIsRequiredAndADescription) {
  const plugin::Registry reg;
  std::vector<std::string> problems;
  const auto all = reg.list(&problems);
  EXPECT_TRUE(problems.empty());
  EXPECT_GE(all.size(), 13u);
  for (const auto& d : all) {
    const Json& s = d.optionsSchema;
    EXPECT_EQ(s.value("additionalProperties", true), false) << d.name;
    const Json req = s.value("required", Json::array());
    for (auto it = s["properties"].begin(); it != s["properties"].end(); ++it) {
      const Json& o = it.value();
      EXPECT_TRUE(o.contains("type") || o.contains("enum")) << d.name << "/" << it.key();
      EXPECT_FALSE(o.value("description", "").empty()) << d.name << "/" << it.key();
      const bool required = std::find(req.begin(), req.end(), it.key()) != req.end();
      const bool optionalValue = o.value("type", "") == "array" || o.value("type", "") == "object";  // absent: not given
      EXPECT_TRUE(o.contains("default") || required || optionalValue) << d.name << "/" << it.key();
    }
  }
}

// docs/plugin-options.md is `pcmpc plugins --markdown`: regenerate it when a plugin's options change.
TEST(PluginOptions, TheDocsTablesAreTheDeclarations) {
  std::ifstream in(std::string(PCMPC_SOURCE_DIR) + "/docs/plugin-options.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), {});
  const e2e::Cli r = e2e::runCli("plugins --markdown", "2>/dev/null");
  EXPECT_EQ(r.rc, 0);
  EXPECT_EQ(r.out, doc) << "docs/plugin-options.md is out of date: run `pcmpc plugins --markdown > docs/plugin-options.md`";
}
