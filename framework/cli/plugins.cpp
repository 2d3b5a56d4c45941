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
#include "cli/table.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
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
  std::printf("\n");
  const Table plugins({{"family", 14, true}, {"name", 20, true}, {"version", 8, true}, {"description", 0, true}});
  const Table options({{"", 3}, {"option", 18, true}, {"type and bounds", 30, true}, {"default", 12, true}, {"description", 0, true}});
  plugins.header();
  for (const auto& d : all) {
    plugins.row({plugin::toString(d.family), d.name, d.version, d.description});
    if (!d.optionsSchema.contains("properties")) continue;
    const json::Json required = d.optionsSchema.value("required", json::Json::array());
    for (auto it = d.optionsSchema["properties"].begin(); it != d.optionsSchema["properties"].end(); ++it) {
      const auto& o = it.value();
      const bool req = std::find(required.begin(), required.end(), it.key()) != required.end();
      const std::string def = o.contains("default") ? "= " + o["default"].dump() : req ? "(required)" : "(none)";
      options.row({"", it.key(), plugin::optionTypeText(o), def, o.value("description", "")});
    }
  }
  for (const auto& p : problems) std::printf("not loadable: %s\n", p.c_str());
  return 0;
}

extern const Command kPluginsCommand;
const Command kPluginsCommand = {"plugins", "plugins [--markdown]", "list the plugins on the search path with their options",
       "Lists the plugin search path and every plugin found on it (family, name, version,\n"
       "description) with its options, types and defaults; libraries that cannot be loaded are\n"
       "listed with the reason. The search path: a hierarchy file's plugin_paths (when allowed with\n"
       "--allow-file-plugin-paths; not used here), $PCMPC_PLUGIN_PATH, the build tree's or the install\n"
       "prefix's plugin folder (the installed ones). A plugin in $PCMPC_PLUGIN_PATH that shadows an\n"
       "installed one of the same file name is a warning naming both.\n"
       "\n"
       "options:\n"
       "  --markdown           the option tables of docs/plugin-options.md instead\n"
       "writes: stdout only.\n",
       {"--markdown"},
    cmdPlugins};

}  // namespace pcmpc::cli
