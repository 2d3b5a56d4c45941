// Unit: framework/plugin/registry -- discovery, ABI checks, schema validation, lifetime.
// Plugins are compiled by the test itself into a temporary folder.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "config/json.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "test_config.hpp"

using namespace pcmpc;
namespace fs = std::filesystem;

namespace {
// The test plugins live in the build tree; each test process (ctest runs every test alone)
// compiles only what is missing or older than its source, into a temporary name then renames.
fs::path tempDir() {
  static const fs::path dir = [] {
    fs::path d = fs::path(PCMPC_BINARY_DIR) / "test-plugins";
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

bool compilePlugin(const std::string& fileName, const std::string& source) {
  const fs::path src = tempDir() / (fileName + ".cpp"), lib = tempDir() / fileName;
  std::string old;
  if (std::ifstream in{src}) old.assign(std::istreambuf_iterator<char>(in), {});
  if (old == source && fs::exists(lib) && fs::last_write_time(lib) >= fs::last_write_time(fs::path(PCMPC_CLI))) return true;
  const fs::path tmpSrc = tempDir() / (fileName + "." + std::to_string(::getpid()) + ".cpp");
  const fs::path tmpLib = tempDir() / (fileName + "." + std::to_string(::getpid()) + ".tmp");
  std::ofstream(tmpSrc) << source;
  const std::string cmd = std::string(PCMPC_TEST_CXX) + " -std=c++17 -shared -fPIC -fvisibility=hidden " +
                          PCMPC_TEST_INCLUDES + " " + tmpSrc.string() + " -o " + tmpLib.string() + " " + PCMPC_TEST_LINK + " 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::fprintf(stderr, "compile failed: %s\n", cmd.c_str());
    return false;
  }
  fs::rename(tmpLib, lib);
  fs::rename(tmpSrc, src);
  return true;
}

const char* kGoodModel = R"(
#include "model/model.hpp"
#include "plugin/plugin_api.hpp"
namespace {
std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json& o) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(1, 1) * o.at("a").get<double>();
  return std::make_unique<pcmpc::model::LinearModel>(A, Eigen::MatrixXd::Ones(1, 1), "scalar");
}
const char* kSchema = R"J({"type": "object", "additionalProperties": false,
  "properties": {"a": {"type": "number", "default": 0.5, "maximum": 2}}})J";
}
PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "scalar", "0.1.0", "test scalar model", kSchema, create)
)";

const char* kWrongAbi = R"(
#include "plugin/plugin_api.hpp"
namespace {
const pcmpc::plugin::PluginInfo* info() {
  static const pcmpc::plugin::PluginInfo i{999, pcmpc::plugin::Family::Model, "oldabi", "0", "old", "{}"};
  return &i;
}
void* make(const nlohmann::json&) { return nullptr; }
}
BOOST_DLL_ALIAS(info, pcmpc_plugin_info)
BOOST_DLL_ALIAS(make, pcmpc_plugin_create)
)";

const char* kNoFactory = R"(
#include "plugin/plugin_api.hpp"
namespace {
const pcmpc::plugin::PluginInfo* info() {
  static const pcmpc::plugin::PluginInfo i{pcmpc::plugin::kAbiVersion, pcmpc::plugin::Family::Model, "nofactory", "0", "x", "{}"};
  return &i;
}
}
BOOST_DLL_ALIAS(info, pcmpc_plugin_info)
)";

class RegistryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ASSERT_TRUE(compilePlugin("pcmpc-model-scalar.so", kGoodModel));
    ASSERT_TRUE(compilePlugin("pcmpc-model-oldabi.so", kWrongAbi));
    ASSERT_TRUE(compilePlugin("pcmpc-model-nofactory.so", kNoFactory));
    setenv("PCMPC_PLUGIN_PATH", tempDir().c_str(), 1);
  }
  template <class F>
  static std::string errorOf(F f) {
    try {
      f();
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
};
}  // namespace

TEST_F(RegistryTest, PluginOnEnvironmentPathIsFoundAndOutlivesTheRegistry) {
  std::shared_ptr<model::Model> m;
  {
    plugin::Registry reg;
    EXPECT_EQ(reg.searchPath().front(), tempDir().string());
    m = reg.create<model::Model>("scalar", {{"a", 0.25}});
  }
  // the library stays loaded while the object lives: calling into it still works
  EXPECT_NEAR(m->step(Eigen::VectorXd::Constant(1, 2.0), Eigen::VectorXd::Constant(1, 1.0))(0), 1.5, 1e-15);
  EXPECT_EQ(m->name(), "scalar");
}

TEST_F(RegistryTest, DefaultsFromTheSchemaAreApplied) {
  auto m = plugin::Registry().create<model::Model>("scalar", nlohmann::json::object());
  EXPECT_NEAR(m->step(Eigen::VectorXd::Constant(1, 2.0), Eigen::VectorXd::Zero(1))(0), 1.0, 1e-15);
}

TEST_F(RegistryTest, UnknownPluginListsEveryPathTried) {
  plugin::Registry reg({"/nonexistent/dir"});
  const std::string msg = errorOf([&] { reg.create<model::Model>("nosuch", {}); });
  EXPECT_NE(msg.find("model plugin 'nosuch' not found"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/nonexistent/dir/pcmpc-model-nosuch.so: not found"), std::string::npos) << msg;
  EXPECT_NE(msg.find(tempDir().string() + "/pcmpc-model-nosuch.so: not found"), std::string::npos) << msg;
}

TEST_F(RegistryTest, WrongAbiVersionIsNamed) {
  const std::string msg = errorOf([] { plugin::Registry().create<model::Model>("oldabi", {}); });
  EXPECT_NE(msg.find("plugin ABI version 999 does not match pcmpc's ABI version"), std::string::npos) << msg;
}

TEST_F(RegistryTest, MissingFactorySymbolIsNamed) {
  const std::string msg = errorOf([] { plugin::Registry().create<model::Model>("nofactory", {}); });
  EXPECT_NE(msg.find("factory symbol 'pcmpc_plugin_create' is missing"), std::string::npos) << msg;
}

TEST_F(RegistryTest, OptionsViolatingTheSchemaNameTheJsonPointer) {
  plugin::Registry reg;
  try {
    reg.create<model::Model>("scalar", {{"a", 5.0}}, "/system/model/options");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/system/model/options/a");
    EXPECT_NE(std::string(e.what()).find("must be <= 2"), std::string::npos) << e.what();
  }
  try {
    reg.create<model::Model>("scalar", {{"b", 1.0}}, "/m");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/m/b");
    EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos) << e.what();
  }
}

TEST_F(RegistryTest, ListingFindsBuiltInAndTestPlugins) {
  std::vector<std::string> problems;
  const auto all = plugin::Registry().list(&problems);
  auto has = [&](const std::string& n, plugin::Family f) {
    for (const auto& d : all)
      if (d.name == n && d.family == f) return true;
    return false;
  };
  EXPECT_TRUE(has("scalar", plugin::Family::Model));
  EXPECT_TRUE(has("linear", plugin::Family::Model));
  EXPECT_TRUE(has("dense-active-set", plugin::Family::QpSolver));
  EXPECT_TRUE(has("ipopt", plugin::Family::NlpSolver));
  EXPECT_EQ(problems.size(), 2u);  // oldabi and nofactory are reported, not listed
}
