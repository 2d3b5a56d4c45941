// pcmpc bench (cli/command.hpp: the command table, the arguments).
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

// Times each controller's per-iteration work over repeated closed-loop runs (same disturbance).
int cmdBench(const Args& a) {
  config::Setup s = load(a);
  const Eigen::MatrixXd w = sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, s.baseDirectory);
  const int reps = a.repeat;
  json::Json report = {{"config", a.config}, {"repetitions", reps}, {"controllers", json::Json::object()}};
  const Table table({{"controller", 16, true}, {"level", 28, true}, {"median_ms", 10}, {"p95_ms", 10}, {"p99_ms", 10}, {"mean_ms", 10},
                     {"max_ms", 10}, {"solves", 8}, {"iter_med", 9}, {"iter_p95", 8}});
  table.header();
  const json::Json& ref = s.reference;
  const std::string source = ref.value("source", std::string());
  const double tsMs = 1e3 * s.system.model->samplingTime();
  for (auto& c : s.controllers) {
    std::vector<double> perIter;
    std::vector<std::vector<double>> perLevel(c.controller->stats().size()), itLevel(perLevel.size());
    double cost = 0, maxAfterFirst = 0, childMax = 0;
    for (int r = 0; r < reps; ++r) {
      const sim::RunResult res = sim::runClosedLoop(*c.controller, s.system, s.simulation.x0, w);
      cost = res.summary.totalCost;
      for (const auto& st : res.steps) perIter.push_back(st.totalMs);
      for (size_t k = 1; k < res.steps.size(); ++k) maxAfterFirst = std::max(maxAfterFirst, res.steps[k].totalMs);
      for (double ms : c.controller->stats().front().solveMs) childMax = std::max(childMax, ms);
      for (size_t l = 0; l < perLevel.size(); ++l) {
        const auto& st = c.controller->stats()[l];
        perLevel[l].insert(perLevel[l].end(), st.solveMs.begin(), st.solveMs.end());
        itLevel[l].insert(itLevel[l].end(), st.iterations.begin(), st.iterations.end());
      }
    }
    const sim::TimeStats iter = sim::timeStats(perIter);
    json::Json cj = {{"per_iteration", io::toJson(iter)}, {"levels", json::Json::object()}, {"total_cost", cost}};
    auto row = [&](const std::string& level, const sim::TimeStats& t, const sim::TimeStats* it) {
      std::vector<std::string> cells = {c.name, level, cell("%.4f", t.median), cell("%.4f", t.p95), cell("%.4f", t.p99),
                                        cell("%.4f", t.mean), cell("%.4f", t.max), cell(static_cast<int>(t.count))};
      if (it) cells.insert(cells.end(), {cell("%.0f", it->median), cell("%.0f", it->p95)});
      table.row(cells);
    };
    row("(per iteration)", iter, nullptr);
    for (size_t l = 0; l < perLevel.size(); ++l) {
      const std::string ln = c.controller->stats()[l].name;
      const sim::TimeStats solves = sim::timeStats(perLevel[l]), iterations = sim::timeStats(itLevel[l]);
      cj["levels"][ln] = io::toJson(solves);
      cj["levels"][ln]["iterations"] = io::toJson(iterations);
      if (!perLevel[l].empty()) row(ln, solves, &iterations);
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
  // solver comparisons: controllers that are the same but for their solvers
  for (const auto& [base, other] : config::solverVariants(json::readFile(a.config))) {
    if (!report["controllers"].contains(base) || !report["controllers"].contains(other)) continue;  // not run (--controller)
    const auto& ta = report["controllers"][base]["per_iteration"];
    const auto& tb = report["controllers"][other]["per_iteration"];
    const double rmed = tb["median"].get<double>() / ta["median"].get<double>();
    const double rm = tb["mean"].get<double>() / ta["mean"].get<double>();
    const double dc = report["controllers"][base]["total_cost"].get<double>() - report["controllers"][other]["total_cost"].get<double>();
    std::printf("  %s / %s (the same but for the solvers): median %.3g, mean %.3g; closed-loop cost difference %.3g\n", other.c_str(),
                base.c_str(), rmed, rm, dc);
    report["ratios"][other + "/" + base] = {{"mean", rm}, {"median", rmed}};
  }
  if (!a.out.empty()) {
    io::ensureOutputDirectory(a.out);
    io::writeFileAtomic((fs::path(a.out) / "bench.json").string(), report.dump(2) + "\n");
  }
  return 0;
}

extern const Command kBenchCommand;
const Command kBenchCommand = {"bench", "bench CONFIG [--repeat R] [-o DIR] [--controller NAME]... [--allow-file-plugin-paths]",
       "per-iteration and per-level solve times over R closed-loop runs",
       "Runs every controller of CONFIG R times on the same disturbance and prints per-iteration and\n"
       "per-level solve times (median, p95, p99, mean, max) and solver iterations, the ratio of every stack to\n"
       "every one-level controller, and every two controllers that are the same but for their solvers.\n"
       "\n"
       "arguments:\n"
       "  CONFIG               hierarchy file\n"
       "options:\n"
       "  --repeat R           closed-loop runs per controller (default 20)\n"
       "  -o, --output DIR     also write DIR/bench.json\n"
       "  --controller NAME    only this controller (repeat for several)\n" +
           std::string(kAllowFilePluginPathsHelp) +
       "writes: stdout, and DIR/bench.json with -o.\n",
       {"--repeat", "-o", "--controller", "--allow-file-plugin-paths"},
    cmdBench};

}  // namespace pcmpc::cli
