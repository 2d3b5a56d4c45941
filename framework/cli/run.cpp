// pcmpc run (cli/command.hpp: the command table, the arguments).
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
#include "io/files.hpp"
#include "io/run_json.hpp"
#include "sim/closed_loop.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdRun(const Args& a) {
  std::signal(SIGINT, onSignal);  // from here on an interrupt ends the run cleanly with partial results
  std::signal(SIGTERM, onSignal);
  config::Setup s = load(a);
  for (const auto& w : inFile(a.config, [&] { return config::checkInitialState(s); })) spdlog::warn("{}", w);
  const std::string dir = outDir(a, s);
  io::ensureOutputDirectory(dir);
  const Eigen::MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, s.baseDirectory);
  writeRunInputs(dir, s, w);
  // the sets each controller was built with (the full report is DIR/sets.json); the columns as
  // wide as their widest cell (a system with more states or inputs has longer lists)
  std::vector<Column> setColumns{{"controller", 16, true}, {"level", 24, true}, {"tube max|e|, max|Ke|", 26, true},
                                 {"tightened state box", 34, true}, {"input box", 0, true}};
  auto vec = [](const Eigen::VectorXd& v) { return cellList("%.4g", std::vector<double>(v.data(), v.data() + v.size())); };
  auto box = [&](const design::Box& b) { return b.empty ? std::string("empty") : "[" + vec(b.lower) + "] .. [" + vec(b.upper) + "]"; };
  std::vector<std::vector<std::string>> setRows;  // (a ray row has three cells)
  for (const auto& c : s.controllers) {
    for (const auto& lv : c.report.levels) {
      std::string ln = lv.name;
      if (ln.rfind(c.name + "/", 0) == 0) ln = ln.substr(c.name.size() + 1);
      setRows.push_back({c.name, ln, "[" + vec(lv.maxAbsE) + "], [" + vec(lv.maxAbsKe) + "]", box(lv.tightenedState), box(lv.tightenedInput)});
    }
    if (c.report.ray) {
      const auto& ray = *c.report.ray;
      setRows.push_back({c.name, "", (ray.nearest > 0 ? "starts along x0's direction from " + cell("%.4g", ray.nearest) + " to " : std::string("largest start along x0's direction: ")) +
                                         cell("%.4g", ray.distance) + " (x0 at " + cell("%.4g", ray.x0Distance) + ")"});
    }
  }
  for (size_t r = 0; r < setRows.size(); ++r)
    for (size_t j = 0; j + 1 < setColumns.size() && j < setRows[r].size(); ++j)  // (the last column is not padded)
      if (setRows[r].size() == setColumns.size() || j < 2) setColumns[j].width = std::max(setColumns[j].width, static_cast<int>(setRows[r][j].size()));
  const Table sets(setColumns);
  sets.header();
  for (const auto& row : setRows) sets.row(row);
  std::printf("\n");
  const bool bar = a.progress && isatty(STDERR_FILENO);
  std::vector<sim::RunSummary> summaries;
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
    io::writeResults(dir, r, names, s.registry->loaded());
    summaries.push_back(r.summary);
    if (!r.summary.error.empty()) {
      if (bar) std::fprintf(stderr, "\n");
      failures.push_back(c.name + ": " + r.summary.error + " (the " + std::to_string(r.steps.size()) + " steps before are saved)");
      continue;
    }
    if (!r.summary.complete) {
      if (bar) std::fprintf(stderr, "\n");
      break;
    }
  }
  std::printf("\n");
  const Table runs({{"controller", 16, true}, {"steps", 5}, {"total_cost", 12}, {"conv", 5}, {"max_viol", 9}, {"tube_v", 6},
                    {"infeas", 6}, {"fallb", 6}, {"switches", 10, true}, {"ms_median", 9}, {"ms_p95", 9}});
  runs.header();
  for (const auto& j : summaries) {
    std::string sw;
    for (const long x : j.phaseSwitchSteps) sw += (sw.empty() ? "" : ",") + std::to_string(x);
    runs.row({j.controller, cell(j.steps), cell("%.2f", j.totalCost), j.converged ? "yes" : "no", cell("%.2e", j.maxConstraintViolation()),
              cell(j.tubeViolations()), cell(j.infeasibleSolves), cell(j.fallbacks), sw.empty() ? "-" : sw,
              cell("%.3f", j.perIteration.median), cell("%.3f", j.perIteration.p95)},
             j.complete ? "" : (j.error.empty() ? "  (incomplete)" : "  (failed)"));
  }
  for (const auto& j : summaries)
    if (!j.phaseNote.empty()) std::printf("\nnote: %s: %s\n", j.controller.c_str(), j.phaseNote.c_str());
  std::printf("\nresults in %s\n", dir.c_str());
  for (const auto& f : failures) std::fprintf(stderr, "pcmpc: error: %s\n", f.c_str());
  if (!failures.empty()) return 1;
  if (gInterrupted) {
    std::fprintf(stderr, "pcmpc: interrupted; the steps already done are saved, summaries marked incomplete\n");
    return 130;
  }
  return 0;
}

extern const Command kRunCommand;
const Command kRunCommand = {"run", "run CONFIG [-o DIR] [--controller NAME]... [--allow-file-plugin-paths]",
       "closed-loop runs, summary table, DIR/<controller>/{summary.json,trajectory.csv}",
       "Builds the controllers of the hierarchy file CONFIG, runs each in closed loop on the same\n"
       "disturbance sequence, prints the sets each was built with and a summary table.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file (docs/json-reference.md)\n"
       "options:\n"
       "  -o, --output DIR     output folder (default: the file's output.directory, else out/<CONFIG name>)\n"
       "  --controller NAME    run only this controller (repeat for several)\n" +
           std::string(kAllowFilePluginPathsHelp) +
       "writes:\n"
       "  DIR/sets.json                   tubes, tightened and terminal sets, checks (as `pcmpc sets`)\n"
       "  DIR/disturbance.csv             the disturbance sequence every controller saw\n"
       "  DIR/<controller>/summary.json   cost, violations, infeasible solves, fallbacks, solve times,\n"
       "                                  the plugins loaded (path, version, SHA-256 of the library)\n"
       "  DIR/<controller>/trajectory.csv per step: x, u, nominal states, costs, solve times\n"
       "exit: 1 when the file is invalid or a controller's run failed (the steps before are saved);\n"
       "130 on SIGINT/SIGTERM (finished steps saved, summaries marked \"complete\": false).\n",
       {"-o", "--controller", "--allow-file-plugin-paths"},
    cmdRun};

}  // namespace pcmpc::cli
