#pragma once
// The pcmpc command: its command table (one Command per file in cli/, each with its help and the
// options it takes), the parsed command line, and what the commands share. Exit codes: 0 done,
// 1 bad input or a failed run, 2 bad command line, 3 internal error (a bug); 4 and 5 are the
// findings of horizon and check-model, 130 an interrupt.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "cli/terminal_progress.hpp"
#include "config/hierarchy.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

/// A mistake on the command line (unknown command or option, missing or malformed argument): exit 2.
class UsageError : public Error {
 public:
  using Error::Error;
};

/// The parsed command line (strictly: every value checked, cli/args.cpp).
struct Args {
  std::string command, config, out;
  std::vector<std::string> controllers, extra;  ///< extra: further positional arguments (merge, help)
  bool progress = true, strict = false, strictCertified = false, noSets = false, help = false, version = false, markdown = false;
  bool allowFilePluginPaths = false;  ///< --allow-file-plugin-paths (config::LoadOptions)
  int runs = 200, jobs = 1, replay = -1;
  std::uint64_t seed = 0;
  std::string shard = "1/1";
  int shardIndex = 0, shardCount = 1;  ///< --shard K/N, parsed
  int repeat = 20;
  int maxHorizon = 60;
  std::string options, box;
  std::string start;       ///< design --start
  double budgetMs = 0.0;   ///< design --budget-ms
  int maxLevels = 4;       ///< design --max-levels
  int maxDecisions = 30;   ///< design --decisions
};

/// One command: its synopsis (after "pcmpc "), a one-line summary for the usage, the detailed help
/// of `pcmpc help NAME`, the options it takes besides the global ones, and what runs it. The usage
/// text and the argument checks both come from these, so they cannot disagree.
struct Command {
  std::string name, synopsis, summary, details;
  std::vector<std::string> options;
  int (*run)(const Args&);
};

/// Every command, in the order of the usage text.
const std::vector<const Command*>& commands();
const Command* findCommand(const std::string& name);
std::string usageText();
std::string commandHelp(const Command& c);
/// Strict parsing: unknown options, options the command does not take, malformed numbers and
/// missing arguments are UsageErrors.
Args parse(const std::vector<std::string>& args);

/// Set by SIGINT/SIGTERM during run and montecarlo (finished work is saved).
extern std::atomic<bool> gInterrupted;
void onSignal(int);
/// The progress line (set in main).
extern TerminalProgress* gTerminal;

// Runs `f`, turning the errors of a hierarchy file into errors that name the file.
template <class F>
auto inFile(const std::string& file, F&& f) {
  try {
    return f();
  } catch (const pcmpc::ConfigError& e) {
    throw Error(file + ": " + e.what());
  }
}


/// The hierarchy file's load options from the command line (--allow-file-plugin-paths).
config::LoadOptions loadOptions(const Args& a);
config::Setup load(const Args& a);
/// The help line of --allow-file-plugin-paths, for the commands that load a hierarchy file.
extern const char* const kAllowFilePluginPathsHelp;
std::string outDir(const Args& a, const config::Setup& s);
/// A run folder's inputs, as `run` and `montecarlo --replay` write them: DIR/sets.json (the
/// controllers' sets report) and DIR/disturbance.csv (one row per step), which `plot` reads.
void writeRunInputs(const std::string& dir, const config::Setup& s, const Eigen::MatrixXd& w);
/// Does a hierarchy (or any JSON below it) name plugin `name`?
bool usesPlugin(const json::Json& j, const std::string& name);
/// The table of a campaign report (montecarlo, merge).
void printCampaign(const json::Json& report);

}  // namespace pcmpc::cli
