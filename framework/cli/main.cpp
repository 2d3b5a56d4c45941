// pcmpc command-line tool: run, validate, sets, bench, horizon, check-model, montecarlo, merge,
// plugins, plot, help. Exit codes: 0 done, 1 bad input or a failed run, 2 bad command line,
// 3 internal error (a bug); 4 and 5 are the findings of horizon and check-model, 130 an interrupt.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cli/terminal_progress.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "sim/closed_loop.hpp"
#include "sim/montecarlo.hpp"
#include "util/error.hpp"

#ifndef PCMPC_VERSION
#define PCMPC_VERSION "unknown"
#endif
#ifndef PCMPC_PLOT_SCRIPT
#define PCMPC_PLOT_SCRIPT ""
#endif
#ifndef PCMPC_INSTALLED_PLOT_SCRIPT
#define PCMPC_INSTALLED_PLOT_SCRIPT ""
#endif

namespace {

using namespace pcmpc;
namespace fs = std::filesystem;

std::atomic<bool> gInterrupted{false};
void onSignal(int) { gInterrupted = true; }
pcmpc::cli::TerminalProgress* gTerminal = nullptr;  // the progress line (main)

/// A mistake on the command line (unknown command or option, missing or malformed argument): exit 2.
class UsageError : public Error {
 public:
  using Error::Error;
};

// One command: its synopsis (after "pcmpc "), a one-line summary for the usage, the detailed help
// of `pcmpc help NAME`, and the options it takes besides the global ones. The usage text and the
// argument checks both come from this table, so they cannot disagree.
struct Command {
  std::string name, synopsis, summary, details;
  std::vector<std::string> options;
};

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

const std::vector<Command>& commands() {
  static const std::vector<Command> all = {
      {"run", "run CONFIG [-o DIR] [--controller NAME]...",
       "closed-loop runs, summary table, DIR/<controller>/{summary.json,trajectory.csv}",
       "Builds the controllers of the hierarchy file CONFIG, runs each in closed loop on the same\n"
       "disturbance sequence, prints the sets each was built with and a summary table.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file (docs/json-reference.md)\n"
       "options:\n"
       "  -o, --output DIR     output folder (default: the file's output.directory, else out/<CONFIG name>)\n"
       "  --controller NAME    run only this controller (repeat for several)\n"
       "writes:\n"
       "  DIR/sets.json                   tubes, tightened and terminal sets, checks (as `pcmpc sets`)\n"
       "  DIR/disturbance.csv             the disturbance sequence every controller saw\n"
       "  DIR/<controller>/summary.json   cost, violations, infeasible solves, fallbacks, solve times\n"
       "  DIR/<controller>/trajectory.csv per step: x, u, nominal states, costs, solve times\n"
       "exit: 1 when the file is invalid or a controller's run failed (the steps before are saved);\n"
       "130 on SIGINT/SIGTERM (finished steps saved, summaries marked \"complete\": false).\n",
       {"-o", "--controller"}},
      {"validate", "validate CONFIG [--controller NAME]... [--strict | --no-sets]",
       "check a hierarchy file (and build every controller)",
       "Checks the hierarchy file CONFIG and builds every controller (plugins, tubes, tightened and\n"
       "terminal sets, the design conditions), checks that x0 can start, and prints \"valid\" and\n"
       "the start-up warnings. With --no-sets it checks everything but the designs, in milliseconds.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file (docs/json-reference.md)\n"
       "options:\n"
       "  --controller NAME    build only this controller (repeat for several)\n"
       "  --strict             every start-up warning is an error: exit 1, listing the warnings\n"
       "  --no-sets            check the schema, every value, shape and size, the gains and the\n"
       "                       plugins' options, but design nothing: no LQR gain, tube or set (their\n"
       "                       checks and the start-up warnings are left out)\n"
       "writes: nothing.\n"
       "exit: 1 when the file is invalid (the message names the file and the JSON pointer).\n",
       {"--controller", "--strict", "--no-sets"}},
      {"sets", "sets CONFIG [-o DIR] [--controller NAME]...",
       "tubes, tightened sets, terminal sets, ray-shooting distances (JSON)",
       "Builds the controllers of CONFIG and prints their sets report as JSON: per controller and\n"
       "level the model, gains, terminal cost, tube, tightened state and input boxes, terminal set,\n"
       "ray-shooting distance along x0, the EP_stability check; and the start-up warnings.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  -o, --output DIR     write DIR/sets.json instead of printing\n"
       "  --controller NAME    only this controller (repeat for several)\n"
       "writes: stdout, or DIR/sets.json with -o.\n",
       {"-o", "--controller"}},
      {"bench", "bench CONFIG [--repeat R] [-o DIR] [--controller NAME]...",
       "per-iteration and per-level solve times over R closed-loop runs",
       "Runs every controller of CONFIG R times on the same disturbance and prints per-iteration and\n"
       "per-level solve times (median, p95, mean) and solver iterations, the ratio of every stack to\n"
       "every one-level controller, and controller \"X-ipopt\" against \"X\".\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  --repeat R           closed-loop runs per controller (default 20)\n"
       "  -o, --output DIR     also write DIR/bench.json\n"
       "  --controller NAME    only this controller (repeat for several)\n"
       "writes: stdout, and DIR/bench.json with -o.\n",
       {"--repeat", "-o", "--controller"}},
      {"horizon", "horizon CONFIG --controller NAME [--max N]",
       "smallest horizon feasible at x0 (one-level controllers)",
       "Tries horizons from the controller's own up to N and prints the first one from which the\n"
       "one-level controller NAME's problem is feasible at x0.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  --controller NAME    the controller (required, exactly one; a tmpc controller)\n"
       "  --max N              largest horizon tried (default 60)\n"
       "writes: stdout only.\n"
       "exit: 4 when no horizon up to N is feasible.\n",
       {"--controller", "--max"}},
      {"check-model", "check-model NAME [--options JSON] [--box JSON]",
       "Jacobians vs differences, g(0), Lipschitz estimate, linearisation",
       "Loads the model plugin NAME and checks it: Jacobians against central differences at 20\n"
       "points of the box, g(0) = f(0, 0) = 0, max |g_i| and a Lipschitz estimate of\n"
       "g(x) = f(x, 0) - A x over the box, and prints the linearisation at the origin.\n"
       "\n"
       "arguments:\n"
       "  NAME                 model plugin name (see `pcmpc plugins`)\n"
       "options:\n"
       "  --options JSON       the plugin's options, a JSON object (default {}); errors name /options/<key>\n"
       "  --box JSON           half-widths of the state box, one per state (default 1 each)\n"
       "writes: stdout only.\n"
       "exit: 5 when the Jacobians disagree (DISAGREE) or g(0) is not zero.\n",
       {"--options", "--box"}},
      {"montecarlo", "montecarlo CONFIG [--runs N] [--seed S] [--jobs J] [--shard K/N] [-o DIR] [--controller NAME]...",
       "N closed-loop runs per controller (uniform and vertex disturbances),\n"
       "DIR/{campaign.json,runs.jsonl,report.json}; resumes an interrupted DIR;\n"
       "with --seed S --replay I: run I of the campaign with full trajectories (DIR/run-I/...)",
       "Runs every controller of CONFIG N times, each run on another disturbance realisation (even\n"
       "runs uniform in W, odd runs random vertices of W), and counts constraint and tube violations,\n"
       "infeasible solves, fallbacks, convergence and the cost distribution (docs/montecarlo.md).\n"
       "Running the same command on the same DIR resumes an interrupted campaign.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  --runs N             runs per controller (default 200)\n"
       "  --seed S             campaign seed, a whole number (default 0)\n"
       "  --jobs J             worker threads, 0 = one per core (default 1)\n"
       "  --shard K/N          only the runs i with i mod N = K-1 (default 1/1); see `pcmpc merge`\n"
       "  --replay I           only run I of the campaign (with --seed S), with full trajectories\n"
       "  -o, --output DIR     campaign folder (default out/<CONFIG name>-montecarlo)\n"
       "  --controller NAME    only this controller (repeat for several)\n"
       "writes:\n"
       "  DIR/campaign.json    the campaign's identity and this folder's shard\n"
       "  DIR/runs.jsonl       one record per controller and run, appended as runs end\n"
       "  DIR/report.json      counts and cost quantiles per controller\n"
       "  DIR/run-I/...        with --replay I: sets.json, disturbance and per-controller results as `run`\n"
       "exit: 130 on SIGINT/SIGTERM (finished runs are kept; run the same command to resume).\n",
       {"--runs", "--seed", "--jobs", "--shard", "--replay", "-o", "--controller"}},
      {"merge", "merge DIR... [-o OUT]", "combine the shards of one campaign into one report",
       "Combines the folders of the shards of one Monte Carlo campaign (`montecarlo --shard K/N`)\n"
       "into the report the whole campaign would have written, prints its table and lists missing\n"
       "shards. Folders of another campaign are refused.\n"
       "\n"
       "arguments:\n"
       "  DIR...               campaign folders (at least one)\n"
       "options:\n"
       "  -o, --output OUT     also write OUT/runs.jsonl and OUT/report.json\n"
       "writes: stdout, and OUT/{runs.jsonl,report.json} with -o.\n",
       {"-o"}},
      {"plugins", "plugins [--markdown]", "list the plugins on the search path with their options",
       "Lists the plugin search path and every plugin found on it (family, name, version,\n"
       "description) with its options, types and defaults; libraries that cannot be loaded are\n"
       "listed with the reason. The search path: the hierarchy file's plugin_paths (not used here),\n"
       "$PCMPC_PLUGIN_PATH, the build tree's or the install prefix's plugin folder.\n"
       "\n"
       "options:\n"
       "  --markdown           the option tables of docs/plugin-options.md instead\n"
       "writes: stdout only.\n",
       {"--markdown"}},
      {"plot", "plot DIR", "draw the figures of a run folder (python3 + matplotlib)",
       "Draws the figures of a folder written by `pcmpc run` (or `montecarlo --replay`) with\n"
       "scripts/plot.py (python3 and matplotlib; $PCMPC_PLOT_SCRIPT overrides the script).\n"
       "\n"
       "arguments:\n"
       "  DIR                  a run folder\n"
       "writes: DIR/plots/*.png (tubes, reach, trajectories, parent_tubes, solve_times).\n",
       {}},
      {"help", "help [COMMAND]", "this help, or the detailed help of COMMAND",
       "Prints the usage, or with COMMAND that command's arguments, options and outputs.\n", {}},
  };
  return all;
}

const Command* findCommand(const std::string& name) {
  for (const auto& c : commands())
    if (c.name == name) return &c;
  return nullptr;
}

std::string usageText() {
  const size_t col = 46;  // summaries start in this column
  std::string t = "usage: pcmpc <command> [arguments]\n";
  for (const auto& c : commands()) {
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

struct Args {
  std::string command, config, out;
  std::vector<std::string> controllers, extra;  ///< extra: further positional arguments (merge, help)
  bool progress = true, strict = false, noSets = false, help = false, version = false, markdown = false;
  int runs = 200, jobs = 1, replay = -1;
  std::uint64_t seed = 0;
  std::string shard = "1/1";
  int repeat = 20;
  int maxHorizon = 60;
  std::string options, box;
};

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
    } else if (s == "--strict") {
      given.push_back(s);
      r.strict = true;
    } else if (s == "--no-sets") {
      given.push_back(s);
      r.noSets = true;
    } else if (s == "-o" || s == "--output") {
      r.out = value("a folder");
    } else if (s == "--repeat") {
      r.repeat = static_cast<int>(wholeNumber(s, value("a count"), 1, 1000000));
    } else if (s == "--options" || s == "--box") {
      (s == "--options" ? r.options : r.box) = value("a JSON value");
    } else if (s == "--max") {
      r.maxHorizon = static_cast<int>(wholeNumber(s, value("a horizon"), 1, 1000));
    } else if (s == "--shard") {
      r.shard = value("K/N");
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
    const std::string what = r.command == "check-model" ? "the model plugin's NAME" : (r.command == "plot" || r.command == "merge") ? "a DIR" : "a CONFIG file";
    throw UsageError(r.command + ": " + what + " is required (usage: pcmpc " + c->synopsis + ")");
  }
  if (r.strict && r.noSets) throw UsageError("validate: --strict and --no-sets exclude each other (the start-up warnings come from the sets)");
  if (r.command == "horizon" && r.controllers.size() != 1)
    throw UsageError("horizon: name one controller with --controller NAME");
  return r;
}

// Runs `f`, turning the errors of a hierarchy file into errors that name the file.
template <class F>
auto inFile(const std::string& file, F&& f) {
  try {
    return f();
  } catch (const pcmpc::ConfigError& e) {
    throw Error(file + ": " + e.what());
  }
}

config::Setup load(const Args& a) {
  const json::Json cfg = json::readFile(a.config);
  const std::string base = fs::path(a.config).parent_path().string();
  return inFile(a.config, [&] { return config::loadSetup(cfg, base, a.controllers); });
}

std::string outDir(const Args& a, const config::Setup& s) {
  if (!a.out.empty()) return a.out;
  if (!s.outputDirectory.empty()) return s.outputDirectory;
  return "out/" + fs::path(a.config).stem().string();
}

json::Json setsReport(const config::Setup& s) {
  json::Json j = {{"controllers", json::Json::object()}, {"warnings", s.warnings}};
  for (const auto& c : s.controllers) j["controllers"][c.name] = c.sets;
  j["x0"] = std::vector<double>(s.simulation.x0.data(), s.simulation.x0.data() + s.simulation.x0.size());
  auto box = [](const sets::Polytope& P) {
    const auto bb = P.boundingBox();  // infinite bounds are written as null
    return json::Json{{"lower", std::vector<double>(bb.first.data(), bb.first.data() + bb.first.size())},
                        {"upper", std::vector<double>(bb.second.data(), bb.second.data() + bb.second.size())}};
  };
  j["system"] = {{"state_names", s.system.stateNames}, {"input_names", s.system.inputNames},
                 {"state_units", s.system.stateUnits}, {"input_units", s.system.inputUnits},
                 {"state_bounds", box(s.system.X)}, {"input_bounds", box(s.system.U)}};
  return j;
}

int cmdRun(const Args& a) {
  std::signal(SIGINT, onSignal);  // from here on an interrupt ends the run cleanly with partial results
  std::signal(SIGTERM, onSignal);
  config::Setup s = load(a);
  for (const auto& w : config::checkInitialState(s)) spdlog::warn("{}", w);
  const std::string dir = outDir(a, s);
  sim::ensureOutputDirectory(dir);
  sim::writeFileAtomic((fs::path(dir) / "sets.json").string(), setsReport(s).dump(2) + "\n");
  const Eigen::MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, s.baseDirectory);
  {
    std::string csv;
    for (int k = 0; k < w.cols(); ++k) {
      for (int i = 0; i < w.rows(); ++i) csv += (i ? "," : "") + std::to_string(w(i, k));
      csv += "\n";
    }
    sim::writeFileAtomic((fs::path(dir) / "disturbance.csv").string(), csv);
  }
  // the sets each controller was built with (the full report is DIR/sets.json)
  std::printf("%-16s %-24s %-26s %-34s %s\n", "controller", "level", "tube max|e|, max|Ke|", "tightened state box", "input box");
  auto fmt = [](const json::Json& v) {
    std::string t;
    for (const auto& x : v) {
      char b[32];
      std::snprintf(b, sizeof b, "%s%.4g", t.empty() ? "" : ", ", x.get<double>());
      t += b;
    }
    return t;
  };
  for (const auto& c : s.controllers) {
    for (const auto& lv : c.sets["levels"]) {
      const auto& ts = lv["tube_support"];
      const auto& xb = lv["tightened_state_box"];
      const auto& vb = lv["tightened_input_box"];
      const std::string tube = "[" + fmt(ts["max_abs_e"]) + "], [" + fmt(ts["max_abs_Ke"]) + "]";
      const std::string xs = xb.contains("lower") ? "[" + fmt(xb["lower"]) + "] .. [" + fmt(xb["upper"]) + "]" : "empty";
      const std::string vs = vb.contains("lower") ? "[" + fmt(vb["lower"]) + "] .. [" + fmt(vb["upper"]) + "]" : "empty";
      std::string ln = lv["name"].get<std::string>();
      if (ln.rfind(c.name + "/", 0) == 0) ln = ln.substr(c.name.size() + 1);
      std::printf("%-16s %-24s %-26s %-34s %s\n", c.name.c_str(), ln.c_str(), tube.c_str(), xs.c_str(), vs.c_str());
    }
    if (c.sets.contains("ray_distance"))
      std::printf("%-16s %-24s largest start along x0's direction: %.4g (x0 at %.4g)\n", c.name.c_str(), "",
                  c.sets["ray_distance"]["distance"].get<double>(), c.sets["ray_distance"]["x0_distance"].get<double>());
  }
  std::printf("\n");
  const bool bar = a.progress && isatty(STDERR_FILENO);
  std::vector<json::Json> summaries;
  std::vector<std::string> failures;
  for (auto& c : s.controllers) {
    auto progress = [&](int k) {
      if (!bar) return;
      const int width = 30, filled = width * k / s.simulation.steps;
      std::fprintf(stderr, "\r%-16s [%s%s] %d/%d", c.name.c_str(), std::string(static_cast<size_t>(filled), '#').c_str(),
                   std::string(static_cast<size_t>(width - filled), '.').c_str(), k, s.simulation.steps);
      if (k == s.simulation.steps) std::fprintf(stderr, "\n");
    };
    sim::RunResult r = sim::runClosedLoop(*c.controller, s.system, s.simulation.x0, w, &gInterrupted, progress);
    std::vector<std::string> names;
    for (const auto& st : c.controller->stats()) names.push_back(st.name);
    sim::writeResults(dir, r, names);
    summaries.push_back(r.summary);
    if (!r.error.empty()) {
      if (bar) std::fprintf(stderr, "\n");
      failures.push_back(c.name + ": " + r.error + " (the " + std::to_string(r.steps.size()) + " steps before are saved)");
      continue;
    }
    if (!r.complete) {
      if (bar) std::fprintf(stderr, "\n");
      break;
    }
  }
  std::printf("\n%-16s %5s %12s %5s %9s %6s %6s %6s %-10s %9s %9s\n", "controller", "steps", "total_cost", "conv",
              "max_viol", "tube_v", "infeas", "fallb", "switches", "ms_median", "ms_p95");
  for (const auto& j : summaries) {
    int tube = 0;
    for (auto& [k, v] : j["tube_violations"].items()) tube += v.get<int>(), (void)k;
    std::string sw;
    for (const auto& x : j["phase_switch_steps"]) sw += (sw.empty() ? "" : ",") + std::to_string(x.get<long>());
    std::printf("%-16s %5d %12.2f %5s %9.2e %6d %6d %6d %-10s %9.3f %9.3f%s\n", j["controller"].get<std::string>().c_str(),
                j["steps"].get<int>(), j["total_cost"].get<double>(), j["converged"].get<bool>() ? "yes" : "no",
                j["max_constraint_violation"].get<double>(), tube, j["infeasible_solves"].get<int>(),
                j["fallbacks"].get<int>(), sw.empty() ? "-" : sw.c_str(),
                j["solve_time_ms"]["per_iteration"]["median"].get<double>(),
                j["solve_time_ms"]["per_iteration"]["p95"].get<double>(), j["complete"].get<bool>() ? "" : (j["error"].is_null() ? "  (incomplete)" : "  (failed)"));
  }
  std::printf("\nresults in %s\n", dir.c_str());
  for (const auto& f : failures) std::fprintf(stderr, "pcmpc: error: %s\n", f.c_str());
  if (!failures.empty()) return 1;
  if (gInterrupted) {
    std::fprintf(stderr, "pcmpc: interrupted; the steps already done are saved, summaries marked incomplete\n");
    return 130;
  }
  return 0;
}

// Times each controller's per-iteration work over repeated closed-loop runs (same disturbance).
int cmdBench(const Args& a) {
  config::Setup s = load(a);
  const Eigen::MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, s.baseDirectory);
  const int reps = a.repeat;
  json::Json report = {{"config", a.config}, {"repetitions", reps}, {"controllers", json::Json::object()}};
  std::printf("%-16s %-28s %10s %10s %10s %10s %10s %8s %9s %8s\n", "controller", "level", "median_ms", "p95_ms", "p99_ms", "mean_ms",
              "max_ms", "solves", "iter_med", "iter_p95");
  const json::Json& ref = s.reference;
  const std::string source = ref.value("source", std::string());
  const double tsMs = 1e3 * s.system.model->samplingTime();
  for (auto& c : s.controllers) {
    std::vector<double> perIter;
    std::vector<std::vector<double>> perLevel(c.controller->stats().size()), itLevel(perLevel.size());
    double cost = 0, maxAfterFirst = 0, childMax = 0;
    for (int r = 0; r < reps; ++r) {
      const sim::RunResult res = sim::runClosedLoop(*c.controller, s.system, s.simulation.x0, w);
      cost = res.summary["total_cost"].get<double>();
      for (const auto& st : res.steps) perIter.push_back(st.totalMs);
      for (size_t k = 1; k < res.steps.size(); ++k) maxAfterFirst = std::max(maxAfterFirst, res.steps[k].totalMs);
      for (double ms : c.controller->stats().front().solveMs) childMax = std::max(childMax, ms);
      for (size_t l = 0; l < perLevel.size(); ++l) {
        const auto& st = c.controller->stats()[l];
        perLevel[l].insert(perLevel[l].end(), st.solveMs.begin(), st.solveMs.end());
        itLevel[l].insert(itLevel[l].end(), st.iterations.begin(), st.iterations.end());
      }
    }
    json::Json cj = {{"per_iteration", sim::timeStats(perIter)}, {"levels", json::Json::object()}, {"total_cost", cost}};
    auto row = [&](const std::string& level, const json::Json& t, const json::Json* it) {
      std::printf("%-16s %-28s %10.4f %10.4f %10.4f %10.4f %10.4f %8d", c.name.c_str(), level.c_str(), t["median"].get<double>(),
                  t["p95"].get<double>(), t["p99"].get<double>(), t["mean"].get<double>(), t["max"].get<double>(), t["count"].get<int>());
      if (it) std::printf(" %9.0f %8.0f", (*it)["median"].get<double>(), (*it)["p95"].get<double>());
      std::printf("\n");
    };
    row("(per iteration)", cj["per_iteration"], nullptr);
    for (size_t l = 0; l < perLevel.size(); ++l) {
      const std::string ln = c.controller->stats()[l].name;
      cj["levels"][ln] = sim::timeStats(perLevel[l]);
      cj["levels"][ln]["iterations"] = sim::timeStats(itLevel[l]);
      if (!perLevel[l].empty()) row(ln, cj["levels"][ln], &cj["levels"][ln]["iterations"]);
    }
    std::printf("%-16s %-28s closed-loop cost %.6g; step median %.2f %%, p99 %.2f %% of the sampling time (%g ms)\n", c.name.c_str(),
                "", cost, 100 * cj["per_iteration"]["median"].get<double>() / tsMs, 100 * cj["per_iteration"]["p99"].get<double>() / tsMs,
                tsMs);
    cj["sampling_time_ms"] = tsMs;
    cj["max_step_after_the_first_ms"] = maxAfterFirst;
    // published timings ("reference" in the file): the ratio measured in this run
    if (ref.contains("ms_per_iteration") && ref["ms_per_iteration"].contains(c.name)) {
      const double paper = ref["ms_per_iteration"][c.name].get<double>();
      const double mean = cj["per_iteration"]["mean"].get<double>(), median = cj["per_iteration"]["median"].get<double>();
      std::printf("%-16s %-28s %s: %.3g ms per iteration; here mean %.4f ms (%.1fx faster), median %.4f ms (%.1fx)\n", c.name.c_str(),
                  "", source.c_str(), paper, mean, paper / mean, median, paper / median);
      cj["reference"] = {{"ms_per_iteration", paper}, {"speedup_mean", paper / mean}, {"speedup_median", paper / median}};
    }
    for (size_t l = 0; l < perLevel.size(); ++l) {
      const std::string ln = c.controller->stats()[l].name;
      if (!ref.contains("ms_per_solve") || !ref["ms_per_solve"].contains(ln) || perLevel[l].empty()) continue;
      const double paper = ref["ms_per_solve"][ln].get<double>();
      const double mean = cj["levels"][ln]["mean"].get<double>(), median = cj["levels"][ln]["median"].get<double>();
      std::printf("%-16s %-28s %s: %.3g ms per solve; here mean %.4f ms (%.1fx faster), median %.4f ms (%.1fx)\n", c.name.c_str(),
                  ln.c_str(), source.c_str(), paper, mean, paper / mean, median, paper / median);
      cj["levels"][ln]["reference"] = {{"ms_per_solve", paper}, {"speedup_mean", paper / mean}, {"speedup_median", paper / median}};
    }
    // an asynchronous Parent: the step latency is the Child's (the first step solves the first plan)
    if (c.controller->numLevels() == 2 && c.controller->level(1).spec().asyncDelay > 0 && childMax > 0) {
      std::printf("%-16s %-28s asynchronous Parent: max step latency after the first step %.4f ms = %.2fx the Child's max solve (%.4f ms)\n",
                  c.name.c_str(), "", maxAfterFirst, maxAfterFirst / childMax, childMax);
      cj["async_max_step_over_child_max_solve"] = maxAfterFirst / childMax;
    }
    report["controllers"][c.name] = cj;
  }
  // ratios of every stack to every one-level controller, measured in this run
  std::printf("\nratios measured in this run (per-iteration time):\n");
  for (const auto& a1 : s.controllers)
    for (const auto& b1 : s.controllers) {
      if (a1.controller->numLevels() < 2 || b1.controller->numLevels() != 1) continue;
      const auto& ta = report["controllers"][a1.name]["per_iteration"];
      const auto& tb = report["controllers"][b1.name]["per_iteration"];
      const double rm = ta["mean"].get<double>() / tb["mean"].get<double>();
      const double rmed = ta["median"].get<double>() / tb["median"].get<double>();
      std::printf("  %s / %s: mean %.3f (%.1fx faster), median %.3f (%.1fx faster)\n", a1.name.c_str(), b1.name.c_str(), rm,
                  1.0 / rm, rmed, 1.0 / rmed);
      report["ratios"][a1.name + "/" + b1.name] = {{"mean", rm}, {"median", rmed}};
    }
  // solver comparisons: a controller "X-ipopt" against "X"
  for (const auto& c1 : s.controllers) {
    const std::string suffix = "-ipopt";
    if (c1.name.size() <= suffix.size() || c1.name.compare(c1.name.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    const std::string base = c1.name.substr(0, c1.name.size() - suffix.size());
    if (!report["controllers"].contains(base)) continue;
    const auto& ta = report["controllers"][base]["per_iteration"];
    const auto& tb = report["controllers"][c1.name]["per_iteration"];
    const double rmed = tb["median"].get<double>() / ta["median"].get<double>();
    const double rm = tb["mean"].get<double>() / ta["mean"].get<double>();
    const double dc = report["controllers"][base]["total_cost"].get<double>() - report["controllers"][c1.name]["total_cost"].get<double>();
    std::printf("  %s is %.1fx faster than %s (median), %.1fx (mean); closed-loop cost difference %.3g\n", base.c_str(), rmed,
                c1.name.c_str(), rm, dc);
    report["ratios"][c1.name + "/" + base] = {{"mean", rm}, {"median", rmed}};
  }
  if (!a.out.empty()) {
    sim::ensureOutputDirectory(a.out);
    sim::writeFileAtomic((fs::path(a.out) / "bench.json").string(), report.dump(2) + "\n");
  }
  return 0;
}

// Smallest horizon from which a one-level controller's problem is feasible at x0.
int cmdHorizon(const Args& a) {
  const json::Json cfg = json::readFile(a.config);
  const std::string name = a.controllers.front();
  if (!cfg.is_object() || !cfg.contains("controllers") || !cfg["controllers"].is_object() || !cfg["controllers"].contains(name))
    throw Error(a.config + ": horizon: no controller '" + name + "'");
  if (!cfg["controllers"][name].is_object())
    throw Error(a.config + ": " + pcmpc::ptr("/controllers", name) + ": expected object, got " + cfg["controllers"][name].type_name());
  const json::Json& own = cfg["controllers"][name].value("horizon", json::Json(1));
  const int first = own.is_number_integer() && own.get<long>() >= 1 && own.get<long>() <= a.maxHorizon ? own.get<int>() : 1;
  const std::string base = fs::path(a.config).parent_path().string();
  for (int N = first; N <= a.maxHorizon; ++N) {
    json::Json c = cfg;
    c["controllers"][name]["horizon"] = N;
    config::Setup s = inFile(a.config, [&] { return config::loadSetup(c, base, {name}); });
    auto& ctl = *s.controllers.front().controller;
    if (ctl.numLevels() != 1) throw Error("horizon: '" + name + "' is a stack; the search is for one-level controllers");
    ctl.step(0, s.simulation.x0);
    const auto& st = ctl.stats().front();
    std::printf("N = %3d: %s\n", N, st.fallbacks == 0 ? "feasible" : (st.infeasible ? "infeasible" : "not solved"));
    if (st.fallbacks == 0) {
      std::printf("smallest feasible horizon of %s from x0: %d\n", name.c_str(), N);
      return 0;
    }
  }
  std::printf("no feasible horizon up to %d\n", a.maxHorizon);
  return 4;
}

// pcmpc check-model NAME [--options JSON] [--box HALF_WIDTHS]: a model plugin's self-check.
int cmdCheckModel(const Args& a) {
  auto parseArg = [](const std::string& what, const std::string& text) {
    try {
      return json::parseText(text, what);
    } catch (const Error& e) {
      throw UsageError(e.what());  // "--options:1:2: not valid JSON: ..."
    }
  };
  const json::Json opts = a.options.empty() ? json::Json::object() : parseArg("--options", a.options);
  const json::Json boxArg = a.box.empty() ? json::Json() : parseArg("--box", a.box);
  const plugin::Registry reg;
  const auto m = reg.create<model::Model>(a.config, opts, "/options");
  const Eigen::Index n = m->nx(), nu = m->nu();
  const Eigen::VectorXd box = a.box.empty() ? Eigen::VectorXd::Ones(n) : json::readVector(boxArg, "--box", n);
  std::printf("model %s: %ld states, %ld inputs, Jacobians: %s, sampling time %g s\n", m->name().c_str(), static_cast<long>(n),
              static_cast<long>(nu), model::toString(m->jacobianKind()), m->samplingTime());
  auto d = m->createData();
  unsigned long long seed = 12345;
  auto rnd = [&] {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) / 9007199254740992.0 * 2 - 1;
  };
  double worst = 0;
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd x(n), u(nu);
    for (Eigen::Index i = 0; i < n; ++i) x(i) = box(i) * rnd();
    for (Eigen::Index i = 0; i < nu; ++i) u(i) = rnd();
    m->calcDiff(*d, x, u);
    const Eigen::MatrixXd Fx = d->Fx, Fu = d->Fu;
    for (Eigen::Index j = 0; j < n + nu; ++j) {
      const double h = 1e-6 * std::max(1.0, j < n ? std::abs(x(j)) : std::abs(u(j - n)));
      Eigen::VectorXd xp = x, xm = x, up = u, um = u;
      if (j < n) xp(j) += h, xm(j) -= h;
      else up(j - n) += h, um(j - n) -= h;
      const Eigen::VectorXd col = (m->step(xp, up) - m->step(xm, um)) / (2 * h);
      const Eigen::VectorXd mine = j < n ? Eigen::VectorXd(Fx.col(j)) : Eigen::VectorXd(Fu.col(j - n));
      worst = std::max(worst, (col - mine).lpNorm<Eigen::Infinity>() / (1.0 + col.lpNorm<Eigen::Infinity>()));
    }
  }
  const bool jacOk = worst < 1e-5;
  std::printf("Jacobians vs central differences (20 points in the box): worst relative difference %.2e  %s\n", worst,
              jacOk ? "ok" : "DISAGREE");
  const auto st = m->structure();
  const auto [A0, B0] = m->linearize(Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(nu));
  const Eigen::MatrixXd A = st ? st->A : A0;
  const Eigen::VectorXd g0 = m->step(Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(nu));
  const bool g0ok = g0.lpNorm<Eigen::Infinity>() < 1e-9;
  std::printf("g(0) = f(0, 0) = [%s]  %s\n", [&] {
    std::string t;
    for (Eigen::Index i = 0; i < n; ++i) t += (i ? ", " : "") + std::to_string(g0(i));
    return t;
  }().c_str(), g0ok ? "ok" : "NONZERO (the origin is not an equilibrium)");
  const auto nb = model::estimateNonlinearity(*m, A, -box, box, n <= 2 ? 201 : 15);
  std::printf("g(x) = f(x, 0) - A x over the box (%s): max |g_i| = [", st ? "A from the model's structure" : "A = linearisation at 0");
  for (Eigen::Index i = 0; i < n; ++i) std::printf("%s%.4g", i ? ", " : "", nb.maxAbs(i));
  std::printf("], Lipschitz estimate %.4g (sampled: a lower bound)\n", nb.lipschitz);
  std::printf("linearisation at the origin:\n  A =\n");
  for (Eigen::Index i = 0; i < n; ++i) {
    std::printf("   ");
    for (Eigen::Index j = 0; j < n; ++j) std::printf(" %10.5g", A0(i, j));
    std::printf("\n");
  }
  std::printf("  B =\n");
  for (Eigen::Index i = 0; i < n; ++i) {
    std::printf("   ");
    for (Eigen::Index j = 0; j < nu; ++j) std::printf(" %10.5g", B0(i, j));
    std::printf("\n");
  }
  return jacOk && g0ok ? 0 : 5;
}

// Whether any "plugin" key of a configuration names `name`.
bool usesPlugin(const json::Json& j, const std::string& name) {
  if (j.is_object() && j.contains("plugin") && j["plugin"] == name) return true;
  if (j.is_structured())
    for (const auto& v : j)
      if (usesPlugin(v, name)) return true;
  return false;
}

void printCampaign(const json::Json& report) {
  std::printf("%-16s %5s %6s %9s %9s %7s %7s %7s %7s %6s %12s %12s %12s\n", "controller", "runs", "failed", "viol_runs",
              "viol_stp", "tube_v", "tube_r", "infeas", "fallb", "conv", "cost_median", "cost_p5", "cost_p95");
  for (const auto& [name, c] : report["controllers"].items()) {
    const bool cost = c.contains("cost");
    std::printf("%-16s %5d %6d %9d %9d %7d %7d %7d %7d %5.1f%% %12.6g %12.6g %12.6g\n", name.c_str(), c["runs"].get<int>(),
                c["failed_runs"].get<int>(), c["runs_with_constraint_violations"].get<int>(),
                c["constraint_violation_steps"].get<int>(), c["tube_violations"].get<int>(),
                c["runs_with_tube_violations"].get<int>(), c["infeasible_solves"].get<int>(), c["fallbacks"].get<int>(),
                100.0 * c["convergence_rate"].get<double>(), cost ? c["cost"]["median"].get<double>() : 0.0,
                cost ? c["cost"]["p5"].get<double>() : 0.0, cost ? c["cost"]["p95"].get<double>() : 0.0);
  }
  const int runs = report["identity"]["runs"].get<int>();
  std::printf("%d of %d runs done%s\n", report["runs_done"].get<int>(), runs,
              report["complete"].get<bool>() ? "" : " (campaign incomplete)");
}

// pcmpc montecarlo CONFIG: N closed-loop runs per controller, threads, shards, resumable.
int cmdMonteCarlo(const Args& a) {
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  sim::CampaignSpec spec;
  try {
    std::tie(spec.shardIndex, spec.shardCount) = sim::parseShard(a.shard);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  const json::Json cfg = json::readFile(a.config);
  config::Setup first = load(a);  // validates and reports errors before any thread starts
  for (const auto& w : config::checkInitialState(first)) spdlog::warn("{}", w);
  std::vector<std::string> names;
  for (const auto& c : first.controllers) names.push_back(c.name);
  if (a.replay >= 0) {  // one run of the campaign, with every trajectory
    const std::string dir = (fs::path(a.out.empty() ? "out/" + fs::path(a.config).stem().string() + "-montecarlo" : a.out) /
                             ("run-" + std::to_string(a.replay)))
                                .string();
    sim::ensureOutputDirectory(dir);
    const json::Json dist = sim::runDisturbance(a.seed, a.replay);
    const Eigen::MatrixXd w = sim::makeDisturbance(dist, first.system.W, first.simulation.steps, first.baseDirectory);
    std::printf("run %d of seed %llu: %s disturbance, seed %s\n", a.replay, static_cast<unsigned long long>(a.seed),
                dist["kind"].get<std::string>().c_str(), dist["seed"].dump().c_str());
    for (auto& c : first.controllers) {
      const sim::RunResult r = sim::runClosedLoop(*c.controller, first.system, first.simulation.x0, w, &gInterrupted);
      std::vector<std::string> levels;
      for (const auto& st : c.controller->stats()) levels.push_back(st.name);
      sim::writeResults(dir, r, levels);
      std::printf("  %-16s cost %.6g, constraint-violation steps %d, fallbacks %d\n", c.name.c_str(),
                  r.summary["total_cost"].get<double>(), r.summary["constraint_violation_steps"].get<int>(),
                  r.summary["fallbacks"].get<int>());
    }
    std::printf("results in %s\n", dir.c_str());
    return gInterrupted ? 130 : 0;
  }
  spec.runs = a.runs;
  spec.seed = a.seed;
  spec.jobs = a.jobs == 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : a.jobs;
  if (spec.jobs > 1 && usesPlugin(cfg, "ipopt"))
    spdlog::warn("montecarlo: Ipopt solves are serialised across the {} threads (MUMPS in Debian 12 is not thread-safe)", spec.jobs);
  const std::string dir = a.out.empty() ? "out/" + fs::path(a.config).stem().string() + "-montecarlo" : a.out;
  sim::ensureOutputDirectory(dir);
  const json::Json identity = sim::campaignIdentity(cfg, spec, names, first.simulation.steps);
  const bool bar = gTerminal && gTerminal->active();
  auto progress = [&](int done, int total) { gTerminal->runs("montecarlo", done, total); };
  const auto tc = std::chrono::steady_clock::now();
  const sim::CampaignOutcome o = sim::runCampaign(first, identity, spec, dir, &gInterrupted, bar ? progress : std::function<void(int, int)>{});
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
  const json::Json& report = o.report;
  std::printf("campaign: %d runs, seed %llu, shard %s, %d thread(s); %d runs done now in %.1f s (%.2f runs/s, every controller)\n",
              spec.runs, static_cast<unsigned long long>(spec.seed), a.shard.c_str(), spec.jobs, o.ranNow, secs,
              secs > 0 ? o.ranNow / secs : 0.0);
  printCampaign(report);
  std::printf("results in %s\n", dir.c_str());
  if (o.interrupted) {
    if (bar) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "pcmpc: interrupted; finished runs are in %s/runs.jsonl, run the same command to resume\n", dir.c_str());
    return 130;
  }
  return 0;
}

int cmdMerge(const Args& a) {
  std::vector<std::string> dirs;
  if (!a.config.empty()) dirs.push_back(a.config);
  dirs.insert(dirs.end(), a.extra.begin(), a.extra.end());
  json::Json report;
  try {
    report = sim::mergeCampaigns(dirs, a.out);
  } catch (const json::Json::exception& e) {  // a hand-edited or foreign campaign.json / runs.jsonl
    throw Error("merge: a campaign file has an unexpected structure: " + std::string(e.what()));
  }
  std::printf("merged %zu folder(s), shards %s\n", dirs.size(), report["merged_shards"].dump().c_str());
  printCampaign(report);
  if (!report["missing_shards"].empty()) std::printf("missing shards: %s\n", report["missing_shards"].dump().c_str());
  if (!a.out.empty()) std::printf("results in %s\n", a.out.c_str());
  return 0;
}

int cmdValidate(const Args& a) {
  if (a.noSets) {
    const json::Json cfg = json::readFile(a.config);
    const std::string base = fs::path(a.config).parent_path().string();
    const config::CheckResult r = inFile(a.config, [&] { return config::checkHierarchy(cfg, base, a.controllers); });
    std::printf("%s: valid except for the sets (not built: --no-sets); %zu controller(s):", a.config.c_str(), r.controllers.size());
    for (const auto& c : r.controllers) std::printf(" %s", c.c_str());
    std::printf("\n");
    return 0;
  }
  config::Setup s = load(a);
  for (const auto& w : inFile(a.config, [&] { return config::checkInitialState(s); })) s.warnings.push_back(w);
  if (a.strict && !s.warnings.empty()) {
    std::string msg = a.config + ": " + std::to_string(s.warnings.size()) + " start-up warning(s), errors with --strict:";
    for (const auto& w : s.warnings) msg += "\n  " + w;
    throw Error(msg);
  }
  std::printf("%s: valid; %zu controller(s):", a.config.c_str(), s.controllers.size());
  for (const auto& c : s.controllers) std::printf(" %s", c.name.c_str());
  std::printf("\n");
  for (const auto& w : s.warnings) std::printf("warning: %s\n", w.c_str());
  return 0;
}

int cmdSets(const Args& a) {
  config::Setup s = load(a);
  const std::string text = setsReport(s).dump(2) + "\n";
  if (a.out.empty()) {
    std::fputs(text.c_str(), stdout);
  } else {
    sim::ensureOutputDirectory(a.out);
    sim::writeFileAtomic((fs::path(a.out) / "sets.json").string(), text);
    std::printf("wrote %s\n", (fs::path(a.out) / "sets.json").c_str());
  }
  return 0;
}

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

int cmdPlot(const Args& a) {
  std::string script = PCMPC_PLOT_SCRIPT;
  if (!fs::exists(script)) script = PCMPC_INSTALLED_PLOT_SCRIPT;
  if (const char* e = std::getenv("PCMPC_PLOT_SCRIPT")) script = e;
  if (script.empty() || !fs::exists(script)) throw Error("plot: cannot find the plotting script (set PCMPC_PLOT_SCRIPT)");
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + a.config + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) throw Error("plot: '" + cmd + "' failed (is python3-matplotlib installed?)");
  return 0;
}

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

}  // namespace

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
    if (a.command == "help") return help(a);
    cli::TerminalProgress terminal(a.progress);  // set computations, campaigns
    gTerminal = &terminal;
    if (a.command == "run") return cmdRun(a);
    if (a.command == "validate") return cmdValidate(a);
    if (a.command == "montecarlo") return cmdMonteCarlo(a);
    if (a.command == "merge") return cmdMerge(a);
    if (a.command == "bench") return cmdBench(a);
    if (a.command == "horizon") return cmdHorizon(a);
    if (a.command == "check-model") return cmdCheckModel(a);
    if (a.command == "sets") return cmdSets(a);
    if (a.command == "plugins") return cmdPlugins(a);
    if (a.command == "plot") return cmdPlot(a);
    throw std::logic_error("command '" + a.command + "' is in the table but has no implementation");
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
