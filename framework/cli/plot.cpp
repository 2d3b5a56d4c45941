// pcmpc plot (cli/command.hpp: the command table, the arguments).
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

#ifndef PCMPC_PLOT_SCRIPT
#define PCMPC_PLOT_SCRIPT ""
#endif
#ifndef PCMPC_INSTALLED_PLOT_SCRIPT
#define PCMPC_INSTALLED_PLOT_SCRIPT ""
#endif

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdPlot(const Args& a) {
  std::string script = PCMPC_PLOT_SCRIPT;
  if (!fs::exists(script)) script = PCMPC_INSTALLED_PLOT_SCRIPT;
  if (const char* e = std::getenv("PCMPC_PLOT_SCRIPT")) script = e;
  if (script.empty() || !fs::exists(script)) throw Error("plot: cannot find the plotting script (set PCMPC_PLOT_SCRIPT)");
  // a folder that is not a run's gets its own message (not a hint about matplotlib)
  if (!fs::is_directory(a.config)) throw Error("plot: '" + a.config + "' is not a folder (a run folder: `pcmpc run -o DIR` or `pcmpc montecarlo --replay I -o DIR`)");
  if (!fs::exists(fs::path(a.config) / "sets.json"))
    throw Error("plot: '" + a.config + "' has no sets.json: it is not a run folder (`pcmpc run -o DIR`, or `pcmpc montecarlo --replay I` for DIR/run-I)");
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + a.config + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) throw Error("plot: '" + cmd + "' failed (is python3-matplotlib installed?)");
  return 0;
}

extern const Command kPlotCommand;
const Command kPlotCommand = {"plot", "plot DIR", "draw the figures of a run folder (python3 + matplotlib)",
       "Draws the figures of a folder written by `pcmpc run` (or `montecarlo --replay`) with\n"
       "scripts/plot.py (python3 and matplotlib; $PCMPC_PLOT_SCRIPT overrides the script).\n"
       "\n"
       "arguments:\n"
       "  DIR                  a run folder\n"
       "writes: DIR/plots/*.png (tubes, reach, trajectories, parent_tubes, solve_times).\n",
       {},
    cmdPlot};

}  // namespace pcmpc::cli
