// pcmpc command-line tool: run, validate, sets, plugins, plot.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "sim/closed_loop.hpp"
#include "sim/montecarlo.hpp"
#include "util/error.hpp"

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

int usage() {
  std::fprintf(stderr,
               "usage: pcmpc <command> [arguments]\n"
               "  run CONFIG [-o DIR] [--controller NAME]...  closed-loop runs, summary table, DIR/<controller>/{summary.json,trajectory.csv}\n"
               "  validate CONFIG                             check a hierarchy file (and build every controller)\n"
               "  sets CONFIG [-o DIR]                        tubes, tightened sets, terminal sets, ray-shooting distances (JSON)\n"
               "  bench CONFIG [--repeat R] [-o DIR]          per-iteration and per-level solve times over R closed-loop runs\n"
               "  horizon CONFIG --controller NAME [--max N]  smallest horizon feasible at x0 (one-level controllers)\n"
               "  check-model NAME [--options JSON] [--box JSON]  Jacobians vs differences, g(0), Lipschitz estimate, linearisation\n"
               "  montecarlo CONFIG [--runs N] [--seed S] [--jobs J] [--shard K/N] [-o DIR]\n"
               "                                              N closed-loop runs per controller (uniform and vertex disturbances),\n"
               "                                              DIR/{campaign.json,runs.jsonl,report.json}; resumes an interrupted DIR\n"
               "  montecarlo CONFIG --seed S --replay I [-o DIR]  run I of the campaign with full trajectories (DIR/run-I/...)\n"
               "  merge DIR... [-o OUT]                       combine the shards of one campaign into one report\n"
               "  plugins                                     list the plugins on the search path with their options\n"
               "  plot DIR                                    draw the figures of a run folder (python3 + matplotlib)\n"
               "options: --verbose (solver and phase logs), --no-progress\n");
  return 2;
}

struct Args {
  std::string command, config, out;
  std::vector<std::string> controllers, extra;  ///< extra: further positional arguments (merge)
  bool progress = true;
  int runs = 200, jobs = 1, replay = -1;
  std::uint64_t seed = 0;
  std::string shard = "1/1";
  int repeat = 20;
  int maxHorizon = 60;
  std::string options, box;
};

Args parse(const std::vector<std::string>& a) {
  Args r;
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string& s = a[i];
    if (s == "--verbose" || s == "-v") {
      spdlog::set_level(spdlog::level::debug);
    } else if (s == "--no-progress") {
      r.progress = false;
    } else if (s == "-o" || s == "--output") {
      if (i + 1 >= a.size()) throw Error(s + " needs a folder");
      r.out = a[++i];
    } else if (s == "--repeat") {
      if (i + 1 >= a.size()) throw Error("--repeat needs a count");
      r.repeat = std::max(1, std::atoi(a[++i].c_str()));
    } else if (s == "--options" || s == "--box") {
      if (i + 1 >= a.size()) throw Error(s + " needs a JSON value");
      (s == "--options" ? r.options : r.box) = a[++i];
    } else if (s == "--max") {
      if (i + 1 >= a.size()) throw Error("--max needs a horizon");
      r.maxHorizon = std::max(1, std::atoi(a[++i].c_str()));
    } else if (s == "--runs" || s == "--jobs" || s == "--replay" || s == "--seed" || s == "--shard") {
      if (i + 1 >= a.size()) throw Error(s + " needs a value");
      const std::string v = a[++i];
      if (s == "--shard") {
        r.shard = v;
        continue;
      }
      char* end = nullptr;
      const unsigned long long x = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || v[0] == '-') throw Error(s + ": expected a whole number >= 0, got '" + v + "'");
      if (s == "--seed") r.seed = x;
      else if (x > 1000000000ULL) throw Error(s + " " + v + ": too large");
      else if (s == "--runs") r.runs = static_cast<int>(x);
      else if (s == "--jobs") r.jobs = static_cast<int>(x);
      else r.replay = static_cast<int>(x);
    } else if (s == "--controller") {
      if (i + 1 >= a.size()) throw Error("--controller needs a name");
      r.controllers.push_back(a[++i]);
    } else if (!s.empty() && s[0] == '-') {
      throw Error("unknown option '" + s + "'");
    } else if (r.command.empty()) {
      r.command = s;
    } else if (r.config.empty()) {
      r.config = s;
    } else if (r.command == "merge") {
      r.extra.push_back(s);
    } else {
      throw Error("unexpected argument '" + s + "'");
    }
  }
  return r;
}

config::Setup load(const Args& a) {
  if (a.config.empty()) throw Error(a.command + ": a CONFIG file is required");
  const config::Json cfg = config::readFile(a.config);
  const std::string base = fs::path(a.config).parent_path().string();
  try {
    return config::loadSetup(cfg, base, a.controllers);
  } catch (const config::ConfigError& e) {
    throw Error(a.config + ": " + e.what());
  }
}

std::string outDir(const Args& a, const config::Setup& s) {
  if (!a.out.empty()) return a.out;
  if (!s.outputDirectory.empty()) return s.outputDirectory;
  return "out/" + fs::path(a.config).stem().string();
}

config::Json setsReport(const config::Setup& s) {
  config::Json j = {{"controllers", config::Json::object()}, {"warnings", s.warnings}};
  for (const auto& c : s.controllers) j["controllers"][c.name] = c.sets;
  j["x0"] = std::vector<double>(s.simulation.x0.data(), s.simulation.x0.data() + s.simulation.x0.size());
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
  auto fmt = [](const config::Json& v) {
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
  std::vector<config::Json> summaries;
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
  config::Json report = {{"config", a.config}, {"repetitions", reps}, {"controllers", config::Json::object()}};
  std::printf("%-16s %-28s %10s %10s %10s %8s %9s %8s\n", "controller", "level", "median_ms", "p95_ms", "mean_ms", "solves",
              "iter_med", "iter_p95");
  for (auto& c : s.controllers) {
    std::vector<double> perIter;
    std::vector<std::vector<double>> perLevel(c.controller->stats().size()), itLevel(perLevel.size());
    double cost = 0;
    for (int r = 0; r < reps; ++r) {
      const sim::RunResult res = sim::runClosedLoop(*c.controller, s.system, s.simulation.x0, w);
      cost = res.summary["total_cost"].get<double>();
      for (const auto& st : res.steps) perIter.push_back(st.totalMs);
      for (size_t l = 0; l < perLevel.size(); ++l) {
        const auto& st = c.controller->stats()[l];
        perLevel[l].insert(perLevel[l].end(), st.solveMs.begin(), st.solveMs.end());
        itLevel[l].insert(itLevel[l].end(), st.iterations.begin(), st.iterations.end());
      }
    }
    config::Json cj = {{"per_iteration", sim::timeStats(perIter)}, {"levels", config::Json::object()}, {"total_cost", cost}};
    auto row = [&](const std::string& level, const config::Json& t, const config::Json* it) {
      std::printf("%-16s %-28s %10.4f %10.4f %10.4f %8d", c.name.c_str(), level.c_str(), t["median"].get<double>(),
                  t["p95"].get<double>(), t["mean"].get<double>(), t["count"].get<int>());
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
    std::printf("%-16s %-28s closed-loop cost %.6g\n", c.name.c_str(), "", cost);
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
  if (a.controllers.size() != 1) throw Error("horizon: name one controller with --controller NAME");
  const config::Json cfg = config::readFile(a.config);
  const std::string name = a.controllers.front();
  if (!cfg.contains("controllers") || !cfg["controllers"].contains(name)) throw Error("horizon: no controller '" + name + "'");
  const int first = cfg["controllers"][name].value("horizon", 1);
  const std::string base = fs::path(a.config).parent_path().string();
  for (int N = first; N <= a.maxHorizon; ++N) {
    config::Json c = cfg;
    c["controllers"][name]["horizon"] = N;
    config::Setup s = config::loadSetup(c, base, {name});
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
  if (a.config.empty()) throw Error("check-model: the model plugin's name is required");
  auto parseArg = [](const std::string& what, const std::string& text) {
    try {
      return config::Json::parse(text);
    } catch (const config::Json::parse_error& e) {
      throw Error(what + ": not valid JSON (" + e.what() + ")");
    }
  };
  const config::Json opts = a.options.empty() ? config::Json::object() : parseArg("--options", a.options);
  const plugin::Registry reg;
  const auto m = reg.create<model::Model>(a.config, opts, "/options");
  const Eigen::Index n = m->nx(), nu = m->nu();
  const Eigen::VectorXd box = a.box.empty() ? Eigen::VectorXd::Ones(n) : config::readVector(parseArg("--box", a.box), "--box", n);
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
bool usesPlugin(const config::Json& j, const std::string& name) {
  if (j.is_object() && j.contains("plugin") && j["plugin"] == name) return true;
  if (j.is_structured())
    for (const auto& v : j)
      if (usesPlugin(v, name)) return true;
  return false;
}

void printCampaign(const config::Json& report) {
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
  if (a.config.empty()) throw Error("montecarlo: a CONFIG file is required");
  if (a.runs < 1) throw Error("--runs: at least 1 run");
  const config::Json cfg = config::readFile(a.config);
  config::Setup first = load(a);  // validates and reports errors before any thread starts
  for (const auto& w : config::checkInitialState(first)) spdlog::warn("{}", w);
  std::vector<std::string> names;
  for (const auto& c : first.controllers) names.push_back(c.name);
  if (a.replay >= 0) {  // one run of the campaign, with every trajectory
    const std::string dir = (fs::path(a.out.empty() ? "out/" + fs::path(a.config).stem().string() + "-montecarlo" : a.out) /
                             ("run-" + std::to_string(a.replay)))
                                .string();
    sim::ensureOutputDirectory(dir);
    const config::Json dist = sim::runDisturbance(a.seed, a.replay);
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
  sim::CampaignSpec spec;
  spec.runs = a.runs;
  spec.seed = a.seed;
  std::tie(spec.shardIndex, spec.shardCount) = sim::parseShard(a.shard);
  spec.jobs = a.jobs == 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : a.jobs;
  if (spec.jobs > 1 && usesPlugin(cfg, "ipopt"))
    spdlog::warn("montecarlo: Ipopt solves are serialised across the {} threads (MUMPS in Debian 12 is not thread-safe)", spec.jobs);
  const std::string dir = a.out.empty() ? "out/" + fs::path(a.config).stem().string() + "-montecarlo" : a.out;
  sim::ensureOutputDirectory(dir);
  const config::Json identity = sim::campaignIdentity(cfg, spec, names, first.simulation.steps);
  bool reused = false;
  auto makeSetup = [&]() -> config::Setup {
    if (!reused) {
      reused = true;
      return std::move(first);
    }
    return load(a);
  };
  const bool bar = a.progress && isatty(STDERR_FILENO);
  auto progress = [&](int done, int total) {
    if (bar) std::fprintf(stderr, "\rmontecarlo: %d/%d runs%s", done, total, done == total ? "\n" : "");
  };
  const sim::CampaignOutcome o = sim::runCampaign(makeSetup, identity, spec, dir, &gInterrupted, progress);
  const config::Json& report = o.report;
  std::printf("campaign: %d runs, seed %llu, shard %s, %d thread(s); %d runs done now\n", spec.runs,
              static_cast<unsigned long long>(spec.seed), a.shard.c_str(), spec.jobs, o.ranNow);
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
  const config::Json report = sim::mergeCampaigns(dirs, a.out);
  std::printf("merged %zu folder(s), shards %s\n", dirs.size(), report["merged_shards"].dump().c_str());
  printCampaign(report);
  if (!report["missing_shards"].empty()) std::printf("missing shards: %s\n", report["missing_shards"].dump().c_str());
  if (!a.out.empty()) std::printf("results in %s\n", a.out.c_str());
  return 0;
}

int cmdValidate(const Args& a) {
  config::Setup s = load(a);
  for (const auto& w : config::checkInitialState(s)) s.warnings.push_back(w);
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

int cmdPlugins() {
  const plugin::Registry reg;
  std::vector<std::string> problems;
  const auto all = reg.list(&problems);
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
  if (a.config.empty()) throw Error("plot: the run folder is required (pcmpc plot DIR)");
  std::string script = PCMPC_PLOT_SCRIPT;
  if (!fs::exists(script)) script = PCMPC_INSTALLED_PLOT_SCRIPT;
  if (const char* e = std::getenv("PCMPC_PLOT_SCRIPT")) script = e;
  if (script.empty() || !fs::exists(script)) throw Error("plot: cannot find the plotting script (set PCMPC_PLOT_SCRIPT)");
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + a.config + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) throw Error("plot: '" + cmd + "' failed (is python3-matplotlib installed?)");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("pcmpc"));
  spdlog::set_pattern("[%l] %v");
  spdlog::set_level(spdlog::level::warn);
  try {
    const Args a = parse(std::vector<std::string>(argv + 1, argv + argc));
    if (a.command.empty()) return usage();
    if (a.command == "run") return cmdRun(a);
    if (a.command == "validate") return cmdValidate(a);
    if (a.command == "montecarlo") return cmdMonteCarlo(a);
    if (a.command == "merge") return cmdMerge(a);
    if (a.command == "bench") return cmdBench(a);
    if (a.command == "horizon") return cmdHorizon(a);
    if (a.command == "check-model") return cmdCheckModel(a);
    if (a.command == "sets") return cmdSets(a);
    if (a.command == "plugins") return cmdPlugins();
    if (a.command == "plot") return cmdPlot(a);
    std::fprintf(stderr, "pcmpc: unknown command '%s'\n", a.command.c_str());
    return usage();
  } catch (const pcmpc::Error& e) {
    std::fprintf(stderr, "pcmpc: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcmpc: internal error: %s\n", e.what());
    return 3;
  }
}
