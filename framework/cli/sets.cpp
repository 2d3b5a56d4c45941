// pcmpc sets (cli/command.hpp: the command table, the arguments).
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
#include "io/files.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdSets(const Args& a) {
  config::Setup s = load(a);
  const std::string text = config::setsReport(s).dump(2) + "\n";
  if (a.out.empty()) {
    std::fputs(text.c_str(), stdout);
  } else {
    io::ensureOutputDirectory(a.out);
    io::writeFileAtomic((fs::path(a.out) / "sets.json").string(), text);
    std::printf("wrote %s\n", (fs::path(a.out) / "sets.json").c_str());
  }
  return 0;
}

extern const Command kSetsCommand;
const Command kSetsCommand = {"sets", "sets CONFIG [-o DIR] [--controller NAME]... [--allow-file-plugin-paths]",
       "tubes, tightened sets, terminal sets, ray-shooting distances (JSON)",
       "Builds the controllers of CONFIG and prints their sets report as JSON: per controller and\n"
       "level the model, gains, terminal cost, tube, tightened state and input boxes, terminal set,\n"
       "ray-shooting distance along x0, the EP_stability check; and the start-up warnings.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  -o, --output DIR     write DIR/sets.json instead of printing\n"
       "  --controller NAME    only this controller (repeat for several)\n" +
           std::string(kAllowFilePluginPathsHelp) +
       "writes: stdout, or DIR/sets.json with -o.\n",
       {"-o", "--controller", "--allow-file-plugin-paths"},
    cmdSets};

}  // namespace pcmpc::cli
