// Unit: framework/plugin/registry -- discovery, ABI checks, schema validation, lifetime.
// Plugins are compiled by the test itself into a temporary folder.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "json/json.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "solver/qp.hpp"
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
  // the flags are part of the cache key: host and plugins must share them (e.g. the sanitizer build)
  const std::string key = std::string("// ") + PCMPC_TEST_CXX + " " + PCMPC_TEST_INCLUDES + "\n" + source;
  std::string old;
  if (std::ifstream in{src}) old.assign(std::istreambuf_iterator<char>(in), {});
  if (old == key && fs::exists(lib) && fs::last_write_time(lib) >= fs::last_write_time(fs::path(PCMPC_CLI))) return true;
  const fs::path tmpSrc = tempDir() / (fileName + "." + std::to_string(::getpid()) + ".cpp");
  const fs::path tmpLib = tempDir() / (fileName + "." + std::to_string(::getpid()) + ".tmp");
  std::ofstream(tmpSrc) << key;
  const std::string cmd = std::string(PCMPC_TEST_CXX) + " -std=c++17 -O2 -DNDEBUG -shared -fPIC -fvisibility=hidden " +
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
PCMPC_PLUGIN(pcmpc::model::Model, "scalar", "0.1.0", "test scalar model", kSchema, create)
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

const char* kBadJacobian = R"(
#include "model/model.hpp"
#include "plugin/plugin_api.hpp"
namespace {
// f(x, u) = [x1 + u; 2 x0], with a deliberately wrong analytic Jacobian
class Bad final : public pcmpc::model::Model {
 public:
  Eigen::Index nx() const override { return 2; }
  Eigen::Index nu() const override { return 1; }
  std::string name() const override { return "badjac"; }
  void calc(pcmpc::model::ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override {
    d.xnext << x(1) + u(0), 2 * x(0);
  }
  void calcDiff(pcmpc::model::ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override {
    calc(d, x, u);
    d.Fx << 0, 1, 3, 0;  // should be 2, not 3
    d.Fu << 1, 0;
  }
  pcmpc::model::JacobianKind jacobianKind() const override { return pcmpc::model::JacobianKind::Analytic; }
};
std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json&) { return std::make_unique<Bad>(); }
}
PCMPC_PLUGIN(pcmpc::model::Model, "badjac", "0.1.0", "wrong Jacobian", "{}", create)
)";

// calls a function that no library defines: a shared library may be linked so (the linker does not
// check), and a lazy load would end the process at the first call
const char* kUndefinedSymbol = R"(
#include "model/model.hpp"
#include "plugin/plugin_api.hpp"
double pcmpc_test_function_no_library_defines(double);
namespace {
std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json&) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(1, 1) * pcmpc_test_function_no_library_defines(0.5);
  return std::make_unique<pcmpc::model::LinearModel>(A, Eigen::MatrixXd::Ones(1, 1), "undefsym");
}
}
PCMPC_PLUGIN(pcmpc::model::Model, "undefsym", "0.1.0", "needs a symbol nobody defines", "{}", create)
)";

std::string runCli(const std::string& args, int& rc) {
  FILE* p = popen((std::string(PCMPC_CLI) + " " + args + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  rc = p ? WEXITSTATUS(pclose(p)) : -1;
  return out;
}

class RegistryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ASSERT_TRUE(compilePlugin("pcmpc-model-scalar.so", kGoodModel));
    ASSERT_TRUE(compilePlugin("pcmpc-model-oldabi.so", kWrongAbi));
    ASSERT_TRUE(compilePlugin("pcmpc-model-nofactory.so", kNoFactory));
    ASSERT_TRUE(compilePlugin("pcmpc-model-badjac.so", kBadJacobian));
    ASSERT_TRUE(compilePlugin("pcmpc-model-undefsym.so", kUndefinedSymbol));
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

TEST_F(RegistryTest, AnUnknownSolverNameIsAnsweredWithTheFamilysPluginsAndTheFamilyItBelongsTo) {
  // the build tree's plugins are on the default search path: "sqp" is an NLP solver
  const std::string msg = errorOf([] { plugin::Registry().create<solver::QpSolver>("sqp", {}); });
  EXPECT_NE(msg.find("qp_solver plugin 'sqp' not found"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'sqp' is a plugin of family nlp_solver, not qp_solver"), std::string::npos) << msg;
  EXPECT_NE(msg.find("qp_solver plugins on the search path, by file name"), std::string::npos) << msg;
  EXPECT_NE(msg.find(" dense-active-set"), std::string::npos) << msg;
  EXPECT_NE(msg.find(" sparse-ipm"), std::string::npos) << msg;
  const std::string typo = errorOf([] { plugin::Registry().create<solver::QpSolver>("dense-activeset", {}); });
  EXPECT_EQ(typo.find("is a plugin of family"), std::string::npos) << typo;
  EXPECT_NE(typo.find(" dense-active-set"), std::string::npos) << typo;
}

TEST_F(RegistryTest, WrongAbiVersionIsNamed) {
  const std::string msg = errorOf([] { plugin::Registry().create<model::Model>("oldabi", {}); });
  EXPECT_NE(msg.find("plugin ABI version 999 does not match pcmpc's ABI version"), std::string::npos) << msg;
}

TEST_F(RegistryTest, MissingFactorySymbolIsNamed) {
  const std::string msg = errorOf([] { plugin::Registry().create<model::Model>("nofactory", {}); });
  EXPECT_NE(msg.find("factory symbol 'pcmpc_plugin_create' is missing"), std::string::npos) << msg;
}

TEST_F(RegistryTest, AnUndefinedSymbolIsALoadErrorNotTheEndOfTheProcess) {
  const std::string msg = errorOf([] { plugin::Registry().create<model::Model>("undefsym", {}, "/system/model"); });
  EXPECT_NE(msg.find("pcmpc-model-undefsym.so: cannot load"), std::string::npos) << msg;
  EXPECT_NE(msg.find("undefined symbol"), std::string::npos) << msg;
  EXPECT_NE(msg.find("pcmpc_test_function_no_library_defines"), std::string::npos) << msg;
  int rc = 0;  // the command: an error in the input (exit 1) that names the library, not a dead process (127)
  const std::string out = runCli("check-model undefsym", rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("undefined symbol"), std::string::npos) << out;
  const std::string listing = runCli("plugins", rc);
  EXPECT_EQ(rc, 0) << listing;
  EXPECT_NE(listing.find("pcmpc-model-undefsym.so"), std::string::npos) << listing;  // reported as a problem
}

TEST_F(RegistryTest, OptionsViolatingTheSchemaNameTheJsonPointer) {
  plugin::Registry reg;
  try {
    reg.create<model::Model>("scalar", {{"a", 5.0}}, "/system/model/options");
    FAIL();
  } catch (const pcmpc::ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/system/model/options/a");
    EXPECT_NE(std::string(e.what()).find("must be <= 2"), std::string::npos) << e.what();
  }
  try {
    reg.create<model::Model>("scalar", {{"b", 1.0}}, "/m");
    FAIL();
  } catch (const pcmpc::ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/m/b");
    EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos) << e.what();
  }
}

TEST_F(RegistryTest, CheckModelFindsJacobiansThatDisagreeWithDifferences) {
  int rc = 0;
  const std::string bad = runCli("check-model badjac", rc);
  EXPECT_EQ(rc, 5) << bad;
  EXPECT_NE(bad.find("DISAGREE"), std::string::npos) << bad;
  const std::string good = runCli("check-model cs2-sine --box [4.18879,4.18879]", rc);
  EXPECT_EQ(rc, 0) << good;
  EXPECT_NE(good.find("ok"), std::string::npos) << good;
  EXPECT_NE(good.find("2.793"), std::string::npos) << good;  // max |sin x1 - 0.46 x1| on |x1| <= 4 pi / 3
  const std::string schema = runCli("check-model scalar --options '{\"a\": 7}'", rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(schema.find("/options/a: must be <= 2"), std::string::npos) << schema;
  const std::string broken = runCli("check-model scalar --options '{a'", rc);
  EXPECT_EQ(rc, 2);  // a malformed command-line argument is a usage error
  EXPECT_NE(broken.find("--options:1:2: not valid JSON"), std::string::npos) << broken;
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
  EXPECT_TRUE(has("badjac", plugin::Family::Model));
  EXPECT_TRUE(has("linear", plugin::Family::Model));
  EXPECT_TRUE(has("dense-active-set", plugin::Family::QpSolver));
  EXPECT_TRUE(has("ipopt", plugin::Family::NlpSolver));
  EXPECT_FALSE(has("undefsym", plugin::Family::Model));
  EXPECT_EQ(problems.size(), 3u);  // oldabi, nofactory and undefsym are reported, not listed
}

TEST(PluginRegistry, ANameTooLongForAPathIsNotFoundNotACrash) {
  // found by fuzz_validate: a plugin name of thousands of characters made the look-up throw
  // boost::filesystem::filesystem_error ("File name too long") past every handler
  const std::string name(5000, 'x');
  try {
    pcmpc::plugin::Registry().create<pcmpc::solver::QpSolver>(name, nlohmann::json::object());
    FAIL() << "no error";
  } catch (const pcmpc::plugin::PluginError& e) {
    EXPECT_NE(std::string(e.what()).find("File name too long"), std::string::npos) << std::string(e.what()).substr(0, 300);
  }
}
