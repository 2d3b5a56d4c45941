// pcmpc horizon (cli/command.hpp: the command table, the arguments).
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
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

// Smallest horizon from which a one-level controller's problem is feasible at x0.
int cmdHorizon(const Args& a) {
  const json::Json cfg = json::readFile(a.config);
  const std::string name = a.controllers.front();
  if (!cfg.is_object() || !cfg.contains("controllers") || !cfg["controllers"].is_object() || !cfg["controllers"].contains(name))
    throw Error(a.config + ": horizon: no controller '" + name + "'");
  if (!cfg["controllers"][name].is_object())
    throw Error(a.config + ": " + pcmpc::ptr("/controllers", name) + ": expected object, got " + cfg["controllers"][name].type_name());
  const json::Json& own = cfg["controllers"][name].value("horizon", json::Json(1));
  const int first = own.is_number_integer() && own.get<long>() >= 1 && own.get<long>() <= a.maxHorizon ? own.get<int>() : 1;
  const std::string base = fs::path(a.config).parent_path().string();
  for (int N = first; N <= a.maxHorizon; ++N) {
    json::Json c = cfg;
    c["controllers"][name]["horizon"] = N;
    config::Setup s = inFile(a.config, [&] { return config::loadSetup(c, base, {name}, loadOptions(a)); });
    auto& ctl = *s.controllers.front().controller;
    if (ctl.numLevels() != 1) throw Error("horizon: '" + name + "' is a stack; the search is for one-level controllers");
    ctl.step(0, s.simulation.x0);
    const auto& st = ctl.stats().front();
    std::printf("N = %3d: %s\n", N,
                st.fallbacks == 0 ? "feasible"
                : st.infeasible   ? "infeasible"
                                  : "not solved (the solver stopped without a verdict: an iteration or time limit, or a numerical failure)");
    if (st.fallbacks == 0) {
      std::printf("smallest feasible horizon of %s from x0: %d\n", name.c_str(), N);
      return 0;
    }
  }
  std::printf("no feasible horizon up to %d\n", a.maxHorizon);
  return 4;
}

extern const Command kHorizonCommand;
const Command kHorizonCommand = {"horizon", "horizon CONFIG --controller NAME [--max N] [--allow-file-plugin-paths]",
       "smallest horizon feasible at x0 (one-level controllers)",
       "Tries horizons from the controller's own up to N and prints the first one from which the\n"
       "one-level controller NAME's problem is feasible at x0.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  --controller NAME    the controller (required, exactly one; a tmpc controller)\n"
       "  --max N              largest horizon tried (default 60)\n" +
           std::string(kAllowFilePluginPathsHelp) +
       "Each horizon tried prints one line: feasible (solved at x0), infeasible (the solver showed\n"
       "that no plan meets the constraints; for a nonlinear level: it found none, a local verdict), or\n"
       "not solved (it stopped without a verdict: an iteration or time limit, or a numerical failure).\n"
       "writes: stdout only.\n"
       "exit: 4 when no horizon up to N is feasible.\n",
       {"--controller", "--max", "--allow-file-plugin-paths"},
    cmdHorizon};

}  // namespace pcmpc::cli
