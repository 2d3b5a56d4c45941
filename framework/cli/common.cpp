// What the commands share: loading a hierarchy file, the output folder, sets.json, campaign tables.
#include <cstdio>
#include <filesystem>

#include "cli/command.hpp"
#include "cli/table.hpp"
#include "io/files.hpp"
#include "json/json.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

std::atomic<bool> gInterrupted{false};
void onSignal(int) { gInterrupted = true; }
TerminalProgress* gTerminal = nullptr;

const char* const kAllowFilePluginPathsHelp =
    "  --allow-file-plugin-paths  search the file's plugin_paths for plugins, before $PCMPC_PLUGIN_PATH\n"
    "                       and the installed ones (also PCMPC_ALLOW_FILE_PLUGIN_PATHS=1); without\n"
    "                       it they are ignored with a warning: only allow a file you trust\n";

config::LoadOptions loadOptions(const Args& a) {
  config::LoadOptions o;
  o.allowFilePluginPaths = a.allowFilePluginPaths;
  return o;
}

config::Setup load(const Args& a) {
  const json::Json cfg = json::readFile(a.config);
  const std::string base = fs::path(a.config).parent_path().string();
  return inFile(a.config, [&] { return config::loadSetup(cfg, base, a.controllers, loadOptions(a)); });
}

std::string outDir(const Args& a, const config::Setup& s) {
  if (!a.out.empty()) return a.out;
  if (!s.outputDirectory.empty()) return s.outputDirectory;
  return "out/" + fs::path(a.config).stem().string();
}

void writeRunInputs(const std::string& dir, const config::Setup& s, const Eigen::MatrixXd& w) {
  io::writeFileAtomic((fs::path(dir) / "sets.json").string(), config::setsReport(s).dump(2) + "\n");
  std::string csv;
  for (int k = 0; k < w.cols(); ++k) {
    for (int i = 0; i < w.rows(); ++i) csv += (i ? "," : "") + std::to_string(w(i, k));
    csv += "\n";
  }
  io::writeFileAtomic((fs::path(dir) / "disturbance.csv").string(), csv);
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
  const Table t({{"controller", 16, true}, {"runs", 5}, {"failed", 6}, {"viol_runs", 9}, {"viol_stp", 9}, {"tube_v", 7}, {"tube_r", 7},
                 {"infeas", 7}, {"fallb", 7}, {"conv", 6}, {"cost_median", 12}, {"cost_p5", 12}, {"cost_p95", 12}});
  t.header();
  for (const auto& item : report["controllers"].items()) {
    const std::string& name = item.key();
    const json::Json& c = item.value();  // (not a structured binding: C++17 lambdas cannot capture one)
    const bool cost = c.contains("cost");
    auto count = [&](const char* key) { return cell(c[key].get<int>()); };
    auto costAt = [&](const char* q) { return cell("%.6g", cost ? c["cost"][q].get<double>() : 0.0); };
    t.row({name, count("runs"), count("failed_runs"), count("runs_with_constraint_violations"), count("constraint_violation_steps"),
           count("tube_violations"), count("runs_with_tube_violations"), count("infeasible_solves"), count("fallbacks"),
           cell("%.1f%%", 100.0 * c["convergence_rate"].get<double>()), costAt("median"), costAt("p5"), costAt("p95")});
  }
  const int runs = report["identity"]["runs"].get<int>();
  std::printf("%d of %d runs done%s\n", report["runs_done"].get<int>(), runs,
              report["complete"].get<bool>() ? "" : " (campaign incomplete)");
}

}  // namespace pcmpc::cli
