// pcmpc montecarlo (cli/command.hpp: the command table, the arguments).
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
#include "campaign/montecarlo.hpp"
#include "io/files.hpp"
#include "io/run_json.hpp"
#include "sim/closed_loop.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

// pcmpc montecarlo CONFIG: N closed-loop runs per controller, threads, shards, resumable.
int cmdMonteCarlo(const Args& a) {
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  campaign::CampaignSpec spec;
  spec.shardIndex = a.shardIndex;
  spec.shardCount = a.shardCount;
  const json::Json cfg = json::readFile(a.config);
  config::Setup first = load(a);  // validates and reports errors before any thread starts
  for (const auto& w : inFile(a.config, [&] { return config::checkInitialState(first); })) spdlog::warn("{}", w);
  std::vector<std::string> names;
  for (const auto& c : first.controllers) names.push_back(c.name);
  if (a.replay >= 0) {  // one run of the campaign, with every trajectory
    const std::string dir = (fs::path(a.out.empty() ? "out/" + fs::path(a.config).stem().string() + "-montecarlo" : a.out) /
                             ("run-" + std::to_string(a.replay)))
                                .string();
    io::ensureOutputDirectory(dir);
    const sim::DisturbanceSpec dist = campaign::runDisturbance(a.seed, a.replay);
    const Eigen::MatrixXd w = sim::makeDisturbance(dist, first.system.W, first.simulation.steps, first.baseDirectory);
    writeRunInputs(dir, first, w);  // (what `pcmpc plot DIR/run-I` reads, as for a run)
    std::printf("run %d of seed %llu: %s disturbance, seed %s\n", a.replay, static_cast<unsigned long long>(a.seed),
                sim::toString(dist.kind), std::to_string(dist.seed).c_str());
    const Eigen::VectorXd x0 = campaign::runStart(first.simulation, a.seed, a.replay);
    if (first.simulation.x0Region) std::printf("  start state %s (from /simulation/x0_region)\n", json::Json(std::vector<double>(x0.data(), x0.data() + x0.size())).dump().c_str());
    for (auto& c : first.controllers) {
      const sim::RunResult r = sim::runClosedLoop(*c.controller, first.system, x0, w, &gInterrupted);
      std::vector<std::string> levels;
      for (const auto& st : c.controller->stats()) levels.push_back(st.name);
      io::writeResults(dir, r, levels, first.registry->loaded());
      std::printf("  %-16s cost %.6g, constraint-violation steps %d, fallbacks %d\n", c.name.c_str(),
                  r.summary.totalCost, r.summary.constraintViolationSteps, r.summary.fallbacks);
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
  io::ensureOutputDirectory(dir);
  const json::Json identity = campaign::campaignIdentity(cfg, spec, names, first.simulation.steps);
  const bool bar = gTerminal && gTerminal->active();
  auto progress = [&](int done, int total) { gTerminal->runs("montecarlo", done, total); };
  const auto tc = std::chrono::steady_clock::now();
  const campaign::CampaignOutcome o = campaign::runCampaign(first, identity, spec, dir, &gInterrupted, bar ? progress : std::function<void(int, int)>{});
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

extern const Command kMontecarloCommand;
const Command kMontecarloCommand = {"montecarlo", "montecarlo CONFIG [--runs N] [--seed S] [--jobs J] [--shard K/N] [-o DIR] [--controller NAME]... [--allow-file-plugin-paths]",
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
       "  --controller NAME    only this controller (repeat for several)\n" +
           std::string(kAllowFilePluginPathsHelp) +
       "writes:\n"
       "  DIR/campaign.json    the campaign's identity and this folder's shard\n"
       "  DIR/runs.jsonl       one record per controller and run, appended as runs end\n"
       "  DIR/report.json      counts and cost quantiles per controller\n"
       "  DIR/run-I/...        with --replay I: sets.json, disturbance and per-controller results as `run`\n"
       "exit: 130 on SIGINT/SIGTERM (finished runs are kept; run the same command to resume).\n",
       {"--runs", "--seed", "--jobs", "--shard", "--replay", "-o", "--controller", "--allow-file-plugin-paths"},
    cmdMonteCarlo};

}  // namespace pcmpc::cli
