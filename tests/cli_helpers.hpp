#pragma once
// Helpers of the end-to-end tests: run the real pcmpc command, scratch folders, example files.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "config/json.hpp"
#include "test_config.hpp"

namespace pcmpc::e2e {

inline std::string example(const std::string& name) { return std::string(PCMPC_SOURCE_DIR) + "/examples/" + name; }

struct Cli {
  int rc;
  std::string out;  ///< stdout and stderr together
};

/// Runs `pcmpc ARGS` through the shell and returns its exit status and output.
inline Cli runCli(const std::string& args) {
  const std::string cmd = std::string(PCMPC_CLI) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  const int rc = p ? pclose(p) : -1;
  return {WEXITSTATUS(rc), out};
}

/// A wait that must cover the program's start-up: 8x longer in the sanitizer run (PCMPC_TEST_QUICK=1).
inline double startupWait(double seconds) {
  const char* q = std::getenv("PCMPC_TEST_QUICK");
  return q && q[0] == '1' ? 8 * seconds : seconds;
}

/// Starts `pcmpc ARGS` in the background, sends `signal` after `seconds`, returns the exit status.
inline int runCliAndSignal(const std::string& args, const std::string& signal, double seconds, const std::string& log) {
  // paths in `args` and `log` must not contain single quotes
  const std::string cmd = "(" + std::string(PCMPC_CLI) + " " + args + " > " + log + " 2>&1 & pid=$!; sleep " +
                          std::to_string(seconds) + "; kill -" + signal + " $pid; wait $pid; echo $?)";
  FILE* p = popen(("bash -c '" + cmd + "'").c_str(), "r");
  char buf[64] = {0};
  if (!p || !fgets(buf, sizeof buf, p)) return -1;
  pclose(p);
  return std::atoi(buf);
}

/// A fresh scratch folder for one test.
inline std::filesystem::path scratch(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("pcmpc-test-" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// Writes a configuration into `dir` and returns its path.
inline std::string writeConfig(const std::filesystem::path& dir, const config::Json& cfg, const std::string& name = "config.json") {
  const auto path = dir / name;
  std::ofstream(path) << cfg.dump(2);
  return path.string();
}

inline bool contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

}  // namespace pcmpc::e2e
