// The pcmpc command: parses the command line and runs one command (cli/command.hpp; each command
// is in its own file in cli/). Exit codes: 0 done, 1 bad input or a failed run, 2 bad command line,
// 3 internal error (a bug); 4 and 5 are the findings of horizon and check-model, 130 an interrupt.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/command.hpp"

#ifndef PCMPC_VERSION
#define PCMPC_VERSION "unknown"
#endif

using namespace pcmpc::cli;

int main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("pcmpc"));
  spdlog::set_pattern("[%l] %v");
  spdlog::set_level(spdlog::level::warn);
  try {
    Args a = parse(std::vector<std::string>(argv + 1, argv + argc));
    if (a.version) {
      std::printf("pcmpc %s\n", PCMPC_VERSION);
      return 0;
    }
    if (a.help && !(a.command == "help" && !a.config.empty())) {  // pcmpc --help, pcmpc CMD --help
      a.config = a.command;
      a.command = "help";
    }
    if (a.command.empty()) {
      std::fputs(usageText().c_str(), stderr);
      return 2;
    }
    const Command* c = findCommand(a.command);  // parse checked that it exists
    if (a.command == "help") return c->run(a);
    TerminalProgress terminal(a.progress);  // set computations, campaigns
    gTerminal = &terminal;
    return c->run(a);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "pcmpc: %s\n(`pcmpc --help` lists the commands)\n", e.what());
    return 2;
  } catch (const pcmpc::Error& e) {
    std::fprintf(stderr, "pcmpc: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcmpc: internal error (a bug in pcmpc; please report it with the command and its input): %s\n", e.what());
    return 3;
  }
}

