// pcmpc validate (cli/command.hpp: the command table, the arguments).
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cli/command.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "tube/guarantee.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdValidate(const Args& a) {
  if (a.noSets) {
    const json::Json cfg = json::readFile(a.config);
    const std::string base = fs::path(a.config).parent_path().string();
    // no library outside the installed plugin folders is loaded: a check that runs no code from
    // a folder the user did not install (the plugins found elsewhere are checked to exist)
    config::LoadOptions o = loadOptions(a);
    o.loadOnlyInstalled = true;
    const config::CheckResult r = inFile(a.config, [&] { return config::checkHierarchy(cfg, base, a.controllers, o); });
    std::printf("%s: valid except for the sets (not built: --no-sets)%s; %zu controller(s):", a.config.c_str(),
                r.notes.empty() ? "" : " and what the plugins not loaded would check (notes below)", r.controllers.size());
    for (const auto& c : r.controllers) std::printf(" %s", c.c_str());
    std::printf("\n");
    for (const auto& w : r.warnings) std::printf("warning: %s\n", w.c_str());
    for (const auto& n : r.notes) std::printf("note: %s\n", n.c_str());
    return 0;
  }
  config::Setup s = [&] {
    // the start-up warnings are this command's output (stdout, below): loadSetup does not also log
    // them to stderr, unless --verbose asked for every log line
    struct Quiet {
      spdlog::level::level_enum before = spdlog::get_level();
      Quiet() {
        if (before >= spdlog::level::warn) spdlog::set_level(spdlog::level::err);
      }
      ~Quiet() { spdlog::set_level(before); }
    } quiet;
    return load(a);
  }();
  for (const auto& w : inFile(a.config, [&] { return config::checkInitialState(s); })) s.warnings.push_back(w);
  // every level's guarantee state (tube/guarantee.hpp); 'none' has a start-up warning of its own
  std::vector<std::string> sampled;
  for (const auto& c : s.controllers)
    for (const auto& g : c.controller->tubeGuarantees())
      if (g.guarantee.state == tube::Guarantee::Sampled) sampled.push_back(g.level + ": " + g.guarantee.note);
  if (a.strict && (!s.warnings.empty() || (a.strictCertified && !sampled.empty()))) {
    std::string msg = a.config + ": ";
    if (!s.warnings.empty()) {
      msg += std::to_string(s.warnings.size()) + " start-up warning(s), errors with --strict:";
      for (const auto& w : s.warnings) msg += "\n  " + w;
    }
    if (a.strictCertified && !sampled.empty()) {
      msg += std::string(s.warnings.empty() ? "" : "\n") + std::to_string(sampled.size()) +
             " level(s) whose tube guarantee is sampled, not certified (errors with --strict=certified):";
      for (const auto& w : sampled) msg += "\n  " + w;
    }
    throw Error(msg);
  }
  std::printf("%s: valid; %zu controller(s):", a.config.c_str(), s.controllers.size());
  for (const auto& c : s.controllers) std::printf(" %s", c.name.c_str());
  std::printf("\n");
  for (const auto& c : s.controllers) {
    std::printf("guarantees: %s:", c.name.c_str());
    const auto gs = c.controller->tubeGuarantees();
    for (size_t i = 0; i < gs.size(); ++i) std::printf("%s %s %s", i ? "," : "", gs[i].level.c_str(), tube::toString(gs[i].guarantee.state));
    std::printf("\n");
  }
  for (const auto& w : sampled) std::printf("sampled: %s\n", w.c_str());
  for (const auto& w : s.warnings) std::printf("warning: %s\n", w.c_str());
  // x0 is checked by ray shooting, an LP: a controller whose top problem is nonlinear is not (not a
  // warning, so --strict can pass; said so that "valid" is not read as "x0 can start")
  for (const auto& c : s.controllers)
    if (!c.report.ray) {
      std::printf("note: %s: whether x0 can start is not checked (its top level is nonlinear; the check is an LP)", c.name.c_str());
      if (c.controller->numLevels() == 1)  // (horizon searches one-level controllers)
        std::printf("; try `pcmpc horizon %s --controller %s`", a.config.c_str(), c.name.c_str());
      else
        std::printf("; a short `pcmpc run` or `pcmpc montecarlo` shows it");
      std::printf("\n");
    }
  return 0;
}

extern const Command kValidateCommand;
const Command kValidateCommand = {"validate", "validate CONFIG [--controller NAME]... [--strict[=certified] | --no-sets] [--allow-file-plugin-paths]",
       "check a hierarchy file (and build every controller)",
       "Checks the hierarchy file CONFIG and builds every controller (plugins, tubes, tightened and\n"
       "terminal sets, the design conditions), checks that x0 can start, and prints \"valid\", the\n"
       "start-up warnings and each level's tube guarantee: certified (an LP/inclusion proof), sampled\n"
       "(a proof relative to a sampled bound, which it names) or none. With --no-sets it checks\n"
       "everything but the designs, in milliseconds.\n"
       "A hierarchy file's plugin_paths are ignored (a warning) unless --allow-file-plugin-paths.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file (docs/json-reference.md)\n"
       "options:\n"
       "  --controller NAME    build only this controller (repeat for several)\n"
       "  --strict             every start-up warning is an error (among them a level whose tube\n"
       "                       guarantee is 'none'): exit 1, listing the warnings\n"
       "  --strict=certified   as --strict, and a level whose tube guarantee is only 'sampled' (it\n"
       "                       rests on a sampled bound, not a proof) is an error too\n"
       "  --no-sets            check the schema, every value, shape and size, the gains and the\n"
       "                       plugins' options, but design nothing: no LQR gain, tube or set (their\n"
       "                       checks and the start-up warnings are left out). It loads no plugin\n"
       "                       outside the installed plugin folders: one found first in\n"
       "                       $PCMPC_PLUGIN_PATH or the file's plugin_paths is checked to exist, not\n"
       "                       loaded, and a note says what that left unchecked (its options; for a\n"
       "                       model, everything that needs its sizes)\n" +
           std::string(kAllowFilePluginPathsHelp) +
       "writes: nothing.\n"
       "exit: 1 when the file is invalid (the message names the file and the JSON pointer).\n",
       {"--controller", "--strict", "--no-sets", "--allow-file-plugin-paths"},
    cmdValidate};

}  // namespace pcmpc::cli
