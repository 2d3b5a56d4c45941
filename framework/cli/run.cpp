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
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "sim/closed_loop.hpp"
#include "sim/montecarlo.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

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

extern const Command kRunCommand;
const Command kRunCommand = {"run", "run CONFIG [-o DIR] [--controller NAME]...",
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
       {"-o", "--controller"},
    cmdRun};

}  // namespace pcmpc::cli
