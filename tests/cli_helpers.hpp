#pragma once
// Helpers of the end-to-end tests: run the real pcmpc command, scratch folders, example files.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "json/json.hpp"
#include "test_config.hpp"

namespace pcmpc::e2e {

inline std::string example(const std::string& name) { return std::string(PCMPC_SOURCE_DIR) + "/examples/" + name; }

struct Cli {
  int rc;
  std::string out;  ///< stdout and stderr together (stdout only with runCliStdout)
};

/// Runs a shell command line and returns its exit status and output (runCli's worker).
inline Cli runCommand(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  const int rc = p ? pclose(p) : -1;
  return {WEXITSTATUS(rc), out};
}
/// Runs `pcmpc ARGS` through the shell and returns its exit status and output. `stream`: what of
/// the command's output is captured ("2>&1": both; "2>/dev/null": stdout; "2>&1 >/dev/null": stderr).
inline Cli runCli(const std::string& args, const std::string& stream = "2>&1") {
  return runCommand(std::string(PCMPC_CLI) + " " + args + " " + stream);
}

/// Starts `pcmpc ARGS` in the background and sends `signal` once the file `ready` exists and is
/// not empty (evidence that the work to interrupt has begun, whatever the machine's load), plus
/// `delay` seconds; gives up waiting after 600 s. Returns the command's exit status.
inline int runCliAndSignal(const std::string& args, const std::string& signal, const std::string& ready, double delay,
                           const std::string& log) {
  // paths must not contain single quotes
  const std::string cmd = "(" + std::string(PCMPC_CLI) + " " + args + " > " + log + " 2>&1 & pid=$!; " +
                          "for i in $(seq 6000); do [ -s " + ready + " ] && break; sleep 0.1; done; sleep " +
                          std::to_string(delay) + "; kill -" + signal + " $pid; wait $pid; echo $?)";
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
inline std::string writeConfig(const std::filesystem::path& dir, const json::Json& cfg, const std::string& name = "config.json") {
  const auto path = dir / name;
  std::ofstream(path) << cfg.dump(2);
  return path.string();
}

inline bool contains(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

}  // namespace pcmpc::e2e
