// pcmpc plugins (cli/command.hpp: the command table, the arguments).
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
#include "sim/closed_loop.hpp"
#include "sim/montecarlo.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdPlugins(const Args& a) {
  const plugin::Registry reg;
  std::vector<std::string> problems;
  const auto all = reg.list(&problems);
  if (a.markdown) {
    std::fputs(plugin::optionsMarkdown(all).c_str(), stdout);
    for (const auto& p : problems) std::fprintf(stderr, "not loadable: %s\n", p.c_str());
    return problems.empty() ? 0 : 1;
  }
  std::printf("search path:\n");
  for (const auto& p : reg.searchPath()) std::printf("  %s\n", p.c_str());
  std::printf("\n%-14s %-20s %-8s %s\n", "family", "name", "version", "description");
  for (const auto& d : all) {
    std::printf("%-14s %-20s %-8s %s\n", plugin::toString(d.family), d.name.c_str(), d.version.c_str(), d.description.c_str());
    if (d.optionsSchema.contains("properties"))
      for (auto it = d.optionsSchema["properties"].begin(); it != d.optionsSchema["properties"].end(); ++it) {
        const auto& o = it.value();
        const std::string type = o.contains("type") ? o["type"].dump() : (o.contains("enum") ? o["enum"].dump() : "any");
        const std::string def = o.contains("default") ? " = " + o["default"].dump() : " (required)";
        std::printf("    %-18s %-10s%s  %s\n", it.key().c_str(), type.c_str(), def.c_str(), o.value("description", "").c_str());
      }
  }
  for (const auto& p : problems) std::printf("not loadable: %s\n", p.c_str());
  return 0;
}

extern const Command kPluginsCommand;
const Command kPluginsCommand = {"plugins", "plugins [--markdown]", "list the plugins on the search path with their options",
       "Lists the plugin search path and every plugin found on it (family, name, version,\n"
       "description) with its options, types and defaults; libraries that cannot be loaded are\n"
       "listed with the reason. The search path: the hierarchy file's plugin_paths (not used here),\n"
       "$PCMPC_PLUGIN_PATH, the build tree's or the install prefix's plugin folder.\n"
       "\n"
       "options:\n"
       "  --markdown           the option tables of docs/plugin-options.md instead\n"
       "writes: stdout only.\n",
       {"--markdown"},
    cmdPlugins};

}  // namespace pcmpc::cli
