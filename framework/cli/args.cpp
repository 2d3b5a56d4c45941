// The command line: the table of commands, the usage and help texts, strict parsing.
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>
#include <tuple>
#include <vector>

#include "cli/command.hpp"

namespace pcmpc::cli {

extern const Command kRunCommand;
extern const Command kValidateCommand;
extern const Command kSetsCommand;
extern const Command kBenchCommand;
extern const Command kHorizonCommand;
extern const Command kDesignCommand;
extern const Command kCheckModelCommand;
extern const Command kMontecarloCommand;
extern const Command kMergeCommand;
extern const Command kPluginsCommand;
extern const Command kPlotCommand;
extern const Command kHelpCommand;

const std::vector<const Command*>& commands() {
  static const std::vector<const Command*> all = {&kRunCommand, &kValidateCommand, &kSetsCommand, &kBenchCommand, &kHorizonCommand, &kDesignCommand, &kCheckModelCommand, &kMontecarloCommand, &kMergeCommand, &kPluginsCommand, &kPlotCommand, &kHelpCommand};
  return all;
}

namespace {
const char* kGlobalOptions =
    "global options (any command):\n"
    "  -v, --verbose    solver and phase logs on stderr (-vv: also each solver iteration)\n"
    "  --no-progress    no progress bar (run, montecarlo)\n"
    "  -h, --help       this help; with a command: that command's help\n"
    "  --version        print the version\n";

const char* kExitCodes =
    "exit codes: 0 done; 1 error in the input (hierarchy file, plugin options, plugin not found, a\n"
    "run that failed); 2 bad command line; 3 internal error (a bug in pcmpc, please report it);\n"
    "4 horizon: no feasible horizon; 5 check-model: the model failed a check; 130 interrupted\n";


// --shard K/N: the K-th of N shards (0-based index, count).
std::pair<int, int> parseShard(const std::string& text) {
  const auto slash = text.find('/');
  int k = 0, n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    size_t p1 = 0, p2 = 0;
    k = std::stoi(text.substr(0, slash), &p1);
    n = std::stoi(text.substr(slash + 1), &p2);
    if (p1 != slash || p2 != text.size() - slash - 1) throw std::invalid_argument("trailing characters");
  } catch (const std::exception&) {
    throw UsageError("--shard: expected K/N with whole numbers (e.g. 3/8), got '" + text + "'");
  }
  if (n < 1 || k < 1 || k > n) throw UsageError("--shard " + text + ": need 1 <= K <= N");
  return {k - 1, n};
}

}  // namespace

const Command* findCommand(const std::string& name) {
  for (const Command* c : commands())
    if (c->name == name) return c;
  return nullptr;
}

std::string usageText() {
  const size_t col = 46;  // summaries start in this column
  std::string t = "usage: pcmpc <command> [arguments]\n";
  for (const Command* cp : commands()) {
    const Command& c = *cp;
    std::string line = "  " + c.synopsis;
    line += line.size() < col ? std::string(col - line.size(), ' ') : "\n" + std::string(col, ' ');
    std::string summary = c.summary;
    for (size_t p = 0; (p = summary.find('\n', p)) != std::string::npos; p += col + 1) summary.insert(p + 1, std::string(col, ' '));
    t += line + summary + "\n";
  }
  t += kGlobalOptions;
  t += "`pcmpc help COMMAND` explains a command's arguments, options and outputs.\n";
  return t + kExitCodes;
}

std::string commandHelp(const Command& c) {
  std::string t = "usage: pcmpc " + c.synopsis + "\n";
  if (c.name == "montecarlo") t += "       pcmpc montecarlo CONFIG --seed S --replay I [-o DIR]\n";
  return t + "\n" + c.details + "\n" + kGlobalOptions;
}

// A whole number >= `minimum` given to option `opt`.
unsigned long long wholeNumber(const std::string& opt, const std::string& v, unsigned long long minimum, unsigned long long maximum) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long x = std::strtoull(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || v[0] == '-' || v[0] == '+' || errno == ERANGE)
    throw UsageError(opt + ": expected a whole number >= " + std::to_string(minimum) + ", got '" + v + "'");
  if (x < minimum) throw UsageError(opt + ": expected a whole number >= " + std::to_string(minimum) + ", got " + v);
  if (x > maximum) throw UsageError(opt + " " + v + ": too large (at most " + std::to_string(maximum) + ")");
  return x;
}

Args parse(const std::vector<std::string>& a) {
  Args r;
  std::vector<std::string> given;  // command-specific options, checked once the command is known
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string& s = a[i];
    auto value = [&](const std::string& what) -> std::string {
      if (i + 1 >= a.size()) throw UsageError(s + " needs " + what);
      given.push_back(s == "--output" ? "-o" : s);
      return a[++i];
    };
    if (s == "--verbose" || s == "-v") {
      spdlog::set_level(spdlog::level::debug);
    } else if (s == "-vv") {
      spdlog::set_level(spdlog::level::trace);
    } else if (s == "--no-progress") {
      r.progress = false;
    } else if (s == "--help" || s == "-h") {
      r.help = true;
    } else if (s == "--version") {
      r.version = true;
    } else if (s == "--markdown") {
      given.push_back(s);
      r.markdown = true;
    } else if (s == "--strict" || s == "--strict=none") {
      given.push_back("--strict");
      r.strict = true;
    } else if (s == "--strict=certified") {
      given.push_back("--strict");
      r.strict = r.strictCertified = true;
    } else if (s.rfind("--strict=", 0) == 0) {
      throw UsageError(s + ": expected --strict (fails on a guarantee 'none') or --strict=certified (also on 'sampled')");
    } else if (s == "--no-sets") {
      given.push_back(s);
      r.noSets = true;
    } else if (s == "--allow-file-plugin-paths") {
      given.push_back(s);
      r.allowFilePluginPaths = true;
    } else if (s == "-o" || s == "--output") {
      r.out = value("a folder");
    } else if (s == "--repeat") {
      r.repeat = static_cast<int>(wholeNumber(s, value("a count"), 1, 1000000));
    } else if (s == "--options" || s == "--box") {
      (s == "--options" ? r.options : r.box) = value("a JSON value");
    } else if (s == "--start") {
      r.start = value("a JSON box or a CSV file");
    } else if (s == "--budget-ms") {
      const std::string v = value("a time in ms");
      char* end = nullptr;
      r.budgetMs = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(r.budgetMs > 0) || !std::isfinite(r.budgetMs))
        throw UsageError("--budget-ms: expected a number of milliseconds > 0, got '" + v + "'");
    } else if (s == "--max-levels") {
      r.maxLevels = static_cast<int>(wholeNumber(s, value("a count"), 1, 12));
    } else if (s == "--decisions") {
      r.maxDecisions = static_cast<int>(wholeNumber(s, value("a count"), 4, 400));
    } else if (s == "--max") {
      r.maxHorizon = static_cast<int>(wholeNumber(s, value("a horizon"), 1, 1000));
    } else if (s == "--shard") {
      r.shard = value("K/N");
      std::tie(r.shardIndex, r.shardCount) = parseShard(r.shard);
    } else if (s == "--seed") {
      r.seed = wholeNumber(s, value("a value"), 0, ~0ULL);
    } else if (s == "--runs" || s == "--jobs" || s == "--replay") {
      const int x = static_cast<int>(wholeNumber(s, value("a value"), s == "--runs" ? 1 : 0, 1000000000ULL));
      (s == "--runs" ? r.runs : s == "--jobs" ? r.jobs : r.replay) = x;
    } else if (s == "--controller") {
      r.controllers.push_back(value("a name"));
    } else if (!s.empty() && s[0] == '-') {
      throw UsageError("unknown option '" + s + "'");
    } else if (r.command.empty()) {
      r.command = s;
    } else if (r.config.empty()) {
      r.config = s;
    } else if (r.command == "merge") {
      r.extra.push_back(s);
    } else {
      throw UsageError("unexpected argument '" + s + "'");
    }
  }
  if (r.command.empty() || r.help || r.version) return r;
  const Command* c = findCommand(r.command);
  if (!c) throw UsageError("unknown command '" + r.command + "'");
  for (const auto& o : given)
    if (std::find(c->options.begin(), c->options.end(), o) == c->options.end())
      throw UsageError(r.command + " does not take " + o + " (see `pcmpc help " + r.command + "`)");
  const bool none = r.command == "plugins", optional = r.command == "help";
  if (none && !r.config.empty()) throw UsageError("unexpected argument '" + r.config + "'");
  if (!none && !optional && r.config.empty()) {
    const std::string what = r.command == "check-model" ? "the model plugin's NAME" : r.command == "design" ? "a SYSTEM file" : (r.command == "plot" || r.command == "merge") ? "a DIR" : "a CONFIG file";
    throw UsageError(r.command + ": " + what + " is required (usage: pcmpc " + c->synopsis + ")");
  }
  if (r.strict && r.noSets) throw UsageError("validate: --strict and --no-sets exclude each other (the start-up warnings come from the sets)");
  if (r.command == "horizon" && r.controllers.size() != 1)
    throw UsageError("horizon: name one controller with --controller NAME");
  return r;
}

}  // namespace pcmpc::cli
