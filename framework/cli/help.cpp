// pcmpc help (cli/command.hpp: the command table, the arguments).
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

int help(const Args& a) {
  if (a.config.empty()) {
    std::fputs(usageText().c_str(), stdout);
    return 0;
  }
  const Command* c = findCommand(a.config);
  if (!c) throw UsageError("help: unknown command '" + a.config + "'");
  std::fputs(commandHelp(*c).c_str(), stdout);
  return 0;
}

extern const Command kHelpCommand;
const Command kHelpCommand = {"help", "help [COMMAND]", "this help, or the detailed help of COMMAND",
       "Prints the usage, or with COMMAND that command's arguments, options and outputs.\n", {},
    help};

}  // namespace pcmpc::cli
