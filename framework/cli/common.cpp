// What the commands share: loading a hierarchy file, the output folder, sets.json, campaign tables.
#include <cstdio>
#include <filesystem>

#include "cli/command.hpp"
#include "json/json.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

std::atomic<bool> gInterrupted{false};
void onSignal(int) { gInterrupted = true; }
TerminalProgress* gTerminal = nullptr;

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

}  // namespace pcmpc::cli
