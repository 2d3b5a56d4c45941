// Issue 34, item 8: plugins load only from places the user chose. A hierarchy file's plugin_paths
// are ignored (a start-up warning) unless allowed; a plugin outside the installed folders that
// shadows an installed one is a warning naming both; `validate --no-sets` loads nothing outside
// the installed folders; summary.json records each loaded library with its SHA-256.
// The untrusted folder holds pcmpc-model-double-integrator.so that is no plugin and whose static
// initialiser writes a marker file (tests/plugins/not_a_plugin.cpp): the marker tells whether
// pcmpc loaded it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_helpers.hpp"
#include "config/hierarchy.hpp"
#include "json/json.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "test_config.hpp"
#include "util/error.hpp"
#include "util/sha256.hpp"

using namespace pcmpc;
using e2e::contains;
using json::Json;
namespace fs = std::filesystem;

namespace {

const std::string kLib = "pcmpc-model-double-integrator.so";

// A scratch folder with a hierarchy file (case study 1's TMPC on double-integrator, 5 steps) whose
// plugin_paths name "plugins", a folder beside it holding the untrusted library.
struct SharedFile {
  fs::path dir, marker, folder;
  std::string file;
};
SharedFile sharedFile(const std::string& name) {
  SharedFile s;
  s.dir = e2e::scratch(name);
  s.folder = s.dir / "plugins";
  fs::create_directories(s.folder);
  fs::copy_file(fs::path(PCMPC_UNTRUSTED_PLUGIN_DIR) / kLib, s.folder / kLib);
  Json cfg = json::readFile(e2e::example("cs1-linear.json"));
  cfg["controllers"] = {{"tmpc", cfg["controllers"]["tmpc"]}};
  cfg["simulation"]["steps"] = 5;
  cfg["plugin_paths"] = {"plugins"};
  s.file = e2e::writeConfig(s.dir, cfg);
  s.marker = s.dir / "marker";
  return s;
}

// `pcmpc ARGS` with the marker's path in the environment, without any allowance from it.
e2e::Cli cli(const SharedFile& s, const std::string& args, const std::string& env = "") {
  return e2e::runCommand("env -u PCMPC_ALLOW_FILE_PLUGIN_PATHS -u PCMPC_PLUGIN_PATH PCMPC_TEST_UNTRUSTED_MARKER=" + s.marker.string() +
                         " " + env + " " + PCMPC_CLI + " " + args + " 2>&1");
}

const char* kIgnored = "/plugin_paths: ignored, no plugin is loaded from /plugin_paths/0 ";

}  // namespace

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  // FIPS 180-2's two-block message (448 bits: the padding needs a block of its own) and a million 'a'
  EXPECT_EQ(sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256Hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, PiecesAndFilesGiveTheSameDigestAsTheWhole) {
  std::string text;
  for (int i = 0; i < 1000; ++i) text += static_cast<char>((i * 7919) % 251);
  const std::string whole = sha256Hex(text);
  for (const size_t piece : {1u, 3u, 55u, 56u, 63u, 64u, 65u, 200u}) {
    Sha256 s;
    for (size_t at = 0; at < text.size(); at += piece) s.update(text.substr(at, piece));
    EXPECT_EQ(s.hex(), whole) << "pieces of " << piece;
  }
  const fs::path f = e2e::scratch("sha256") / "bytes";
  std::ofstream(f, std::ios::binary) << text;
  EXPECT_EQ(sha256File(f.string()), whole);
  // the same as coreutils' sha256sum, on a real library
  const std::string lib = std::string(PCMPC_BINARY_DIR) + "/plugins/" + kLib;
  const e2e::Cli sum = e2e::runCommand("sha256sum " + lib);
  ASSERT_EQ(sum.rc, 0) << sum.out;
  EXPECT_EQ(sum.out.substr(0, 64), sha256File(lib));
  EXPECT_THROW(sha256File((f.parent_path() / "missing").string()), Error);
}

TEST(PluginSafety, ValidateNoSetsIgnoresTheFilesPluginPathsAndRunsNothingFromThem) {
  const SharedFile s = sharedFile("no-sets");
  const e2e::Cli r = cli(s, "validate --no-sets " + s.file);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_FALSE(fs::exists(s.marker)) << "the library beside the file was loaded";
  EXPECT_TRUE(contains(r.out, "warning: " + std::string(kIgnored) + s.folder.string())) << r.out;
  EXPECT_TRUE(contains(r.out, "--allow-file-plugin-paths")) << r.out;
}

TEST(PluginSafety, ValidateIgnoresTheFilesPluginPathsAndStrictFailsOnTheWarning) {
  const SharedFile s = sharedFile("validate");
  const e2e::Cli r = cli(s, "validate " + s.file);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_FALSE(fs::exists(s.marker)) << "the library beside the file was loaded";
  EXPECT_TRUE(contains(r.out, "warning: " + std::string(kIgnored) + s.folder.string())) << r.out;
  const e2e::Cli strict = cli(s, "validate --strict " + s.file);
  EXPECT_EQ(strict.rc, 1) << strict.out;
  EXPECT_TRUE(contains(strict.out, "start-up warning(s), errors with --strict")) << strict.out;
  EXPECT_TRUE(contains(strict.out, kIgnored)) << strict.out;
  EXPECT_FALSE(fs::exists(s.marker));
}

TEST(PluginSafety, RunIgnoresTheFilesPluginPathsAndItsSummaryRecordsTheInstalledPlugins) {
  const SharedFile s = sharedFile("run");
  const fs::path out = s.dir / "out";
  const e2e::Cli r = cli(s, "run " + s.file + " --no-progress -o " + out.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_FALSE(fs::exists(s.marker)) << "the library beside the file was loaded";
  EXPECT_TRUE(contains(r.out, kIgnored + s.folder.string())) << r.out;
  // summary.json: every library loaded, with its path, version and SHA-256
  const Json plugins = json::readFile((out / "tmpc" / "summary.json").string()).at("plugins");
  ASSERT_TRUE(plugins.is_array());
  bool model = false, qp = false, tube = false;
  for (const auto& p : plugins) {
    const std::string path = p.at("path").get<std::string>();
    EXPECT_EQ(fs::path(path).parent_path(), fs::path(PCMPC_BINARY_DIR) / "plugins") << p.dump();  // all installed (build tree)
    EXPECT_EQ(p.at("sha256").get<std::string>(), sha256File(path)) << p.dump();
    EXPECT_FALSE(p.at("version").get<std::string>().empty()) << p.dump();
    const std::string family = p.at("family"), name = p.at("name");
    EXPECT_EQ(fs::path(path).filename(), plugin::Registry::fileName(family == "model"       ? plugin::Family::Model
                                                                    : family == "qp_solver" ? plugin::Family::QpSolver
                                                                    : family == "nlp_solver" ? plugin::Family::NlpSolver
                                                                                             : plugin::Family::TubeDesigner,
                                                                    name))
        << p.dump();
    model = model || (family == "model" && name == "double-integrator");
    qp = qp || family == "qp_solver";
    tube = tube || family == "tube_designer";
  }
  EXPECT_TRUE(model && qp && tube) << plugins.dump(2);
}

TEST(PluginSafety, AllowedPluginPathsAreSearchedFirstAndALibraryThatIsNoPluginIsAnError) {
  const SharedFile s = sharedFile("allowed");
  for (const std::string how : {"flag", "environment"}) {
    fs::remove(s.marker);
    const e2e::Cli r = how == "flag" ? cli(s, "validate --allow-file-plugin-paths " + s.file)
                                     : cli(s, "validate " + s.file, "PCMPC_ALLOW_FILE_PLUGIN_PATHS=1");
    EXPECT_EQ(r.rc, 1) << how << ": " << r.out;
    EXPECT_TRUE(fs::exists(s.marker)) << how << ": the user allowed the folder: its library is loaded";
    EXPECT_TRUE(contains(r.out, "/system/model/plugin: model plugin 'double-integrator' not found (the first file of its name")) << r.out;
    EXPECT_TRUE(contains(r.out, (s.folder / kLib).string() + ": not a pcmpc plugin")) << r.out;
    EXPECT_FALSE(contains(r.out, kIgnored)) << r.out;
  }
  fs::remove(s.marker);
  const e2e::Cli run = cli(s, "run --allow-file-plugin-paths " + s.file + " --no-progress -o " + (s.dir / "out").string());
  EXPECT_EQ(run.rc, 1) << run.out;
  EXPECT_TRUE(fs::exists(s.marker));
  EXPECT_TRUE(contains(run.out, "not a pcmpc plugin")) << run.out;
  // another value of the variable is no allowance
  fs::remove(s.marker);
  const e2e::Cli zero = cli(s, "validate " + s.file, "PCMPC_ALLOW_FILE_PLUGIN_PATHS=0");
  EXPECT_EQ(zero.rc, 0) << zero.out;
  EXPECT_FALSE(fs::exists(s.marker));
}

TEST(PluginSafety, ValidateNoSetsLoadsNothingOutsideTheInstalledFoldersEvenWhenAllowed) {
  const SharedFile s = sharedFile("no-sets-allowed");
  const e2e::Cli r = cli(s, "validate --no-sets --allow-file-plugin-paths " + s.file);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_FALSE(fs::exists(s.marker)) << "validate --no-sets loaded a library outside the installed folders";
  const std::string lib = (s.folder / kLib).string(), installed = std::string(PCMPC_BINARY_DIR) + "/plugins/" + kLib;
  EXPECT_TRUE(contains(r.out, "warning: model plugin 'double-integrator': " + lib +
                                  " (a folder of the hierarchy file's plugin_paths) shadows the installed " + installed))
      << r.out;
  EXPECT_TRUE(contains(r.out, "note: /system/model/plugin: model plugin 'double-integrator' is " + lib)) << r.out;
  EXPECT_TRUE(contains(r.out, "nothing of this file ran")) << r.out;
  EXPECT_TRUE(contains(r.out, "1 controller(s): tmpc")) << r.out;
  // the same folder through $PCMPC_PLUGIN_PATH: not loaded either
  const e2e::Cli env = cli(s, "validate --no-sets " + s.file, "PCMPC_PLUGIN_PATH=" + s.folder.string());
  EXPECT_EQ(env.rc, 0) << env.out;
  EXPECT_FALSE(fs::exists(s.marker));
  EXPECT_TRUE(contains(env.out, "(a folder of $PCMPC_PLUGIN_PATH) shadows the installed " + installed)) << env.out;
}

TEST(PluginSafety, AnInstalledPluginShadowedThroughTheEnvironmentIsAWarningNamingBothPaths) {
  const fs::path dir = e2e::scratch("shadow");
  const std::string installed = std::string(PCMPC_BINARY_DIR) + "/plugins/" + kLib;
  fs::copy_file(installed, dir / kLib);  // a real plugin, the same build: loadable
  const e2e::Cli r = e2e::runCommand("env -u PCMPC_ALLOW_FILE_PLUGIN_PATHS PCMPC_PLUGIN_PATH=" + dir.string() + " " + PCMPC_CLI +
                                     " validate " + e2e::example("cs1-linear.json") + " --controller tmpc 2>&1");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "warning: model plugin 'double-integrator': " + (dir / kLib).string() +
                                  " (a folder of $PCMPC_PLUGIN_PATH) shadows the installed " + installed))
      << r.out;
  // in the library: the registry's warnings, and Setup::warnings
  setenv("PCMPC_PLUGIN_PATH", dir.c_str(), 1);
  plugin::Registry reg;
  reg.logWarnings(false);
  reg.create<model::Model>("double-integrator", Json::object());
  ASSERT_EQ(reg.warnings().size(), 1u);
  EXPECT_TRUE(contains(reg.warnings()[0], installed)) << reg.warnings()[0];
  ASSERT_EQ(reg.loaded().size(), 1u);
  EXPECT_EQ(reg.loaded()[0].path, (dir / kLib).string());
  EXPECT_EQ(reg.loaded()[0].sha256, sha256File(installed));  // (a copy)
  const config::Setup setup = config::loadSetup(json::readFile(e2e::example("cs1-linear.json")), "", {"tmpc"});
  bool warned = false;
  for (const auto& w : setup.warnings) warned = warned || contains(w, "shadows the installed " + installed);
  EXPECT_TRUE(warned);
  unsetenv("PCMPC_PLUGIN_PATH");
}

TEST(PluginSafety, APluginNotFoundNamesTheIgnoredFoldersAndWhichHoldsIt) {
  Json cfg = json::readFile(e2e::example("cs2-nonlinear.json"));
  cfg["controllers"] = {{"tmpc-extended", cfg["controllers"]["tmpc-extended"]}};
  cfg["plugin_paths"] = {PCMPC_FAULT_PLUGIN_DIR};
  cfg["system"]["model"] = {{"plugin", "faulty"}};
  unsetenv("PCMPC_ALLOW_FILE_PLUGIN_PATHS");
  try {
    config::checkHierarchy(cfg, "");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/system/model/plugin");
    EXPECT_TRUE(contains(e.what(), "not searched, the hierarchy file's plugin_paths")) << e.what();
    EXPECT_TRUE(contains(e.what(), std::string(PCMPC_FAULT_PLUGIN_DIR) + " (holds pcmpc-model-faulty.so)")) << e.what();
  }
  config::LoadOptions allow;
  allow.allowFilePluginPaths = true;
  EXPECT_EQ(config::checkHierarchy(cfg, "", {}, allow).nx, 2);
  cfg["plugin_paths"] = {PCMPC_FAULT_PLUGIN_DIR, ""};
  try {
    config::checkHierarchy(cfg, "", {}, allow);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/plugin_paths/1");
  }
}
