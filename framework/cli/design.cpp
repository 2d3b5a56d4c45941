// pcmpc design (cli/command.hpp: the command table, the arguments).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "autodesign/autodesign.hpp"
#include "cli/command.hpp"
#include "cli/table.hpp"
#include "io/files.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdDesign(const Args& a) {
  if (a.start.empty()) throw UsageError("design: --start REGION is required (a JSON box {\"lower\": [...], \"upper\": [...]} or a CSV file)");
  if (a.budgetMs <= 0) throw UsageError("design: --budget-ms B is required (the compute budget of one step, in ms)");
  autodesign::Request r;
  r.system = json::readFile(a.config);
  r.baseDirectory = fs::path(a.config).parent_path().string();
  r.budgetMs = a.budgetMs;
  r.maxLevels = a.maxLevels;
  r.maxDecisions = a.maxDecisions;
  r.start = a.start;
  const std::string out = a.out.empty() ? "out/" + fs::path(a.config).stem().string() + "-designed.json" : a.out;
  {  // the output's folder first: a design is not worked out to be lost
    const std::string dir = fs::path(out).has_parent_path() ? fs::path(out).parent_path().string() : ".";
    io::ensureOutputDirectory(dir);
    if (::access(dir.c_str(), W_OK) != 0) throw Error("-o " + out + ": the folder " + dir + " is not writable");
  }
  autodesign::Outcome o;
  try {
    o = inFile(a.config, [&] { return autodesign::designHierarchy(r); });
  } catch (const autodesign::RegionError& e) {
    if (e.inArgument()) throw UsageError(e.what());
    throw;
  }
  io::writeFileAtomic(out, o.hierarchy.dump(2) + "\n");

  std::printf("design of %s: %d level%s (%s), %zu start point%s, budget %.4g ms per step, designed in %.1f s\n", a.config.c_str(), o.levels,
              o.levels == 1 ? "" : "s", o.levels == 1 ? "a TMPC suffices" : "a Parent-Child stack", o.start.points.size(),
              o.start.points.size() == 1 ? "" : "s", r.budgetMs, o.designSeconds);
  for (const auto& l : o.design) {
    std::printf("\n%s\n", l.name.c_str());
    const Table t({{"choice", 24, true}, {"value", 44, true}, {"reason", 0, true}});
    for (const auto& c : l.choices) t.row({c.what, c.value, c.reason});
  }
  std::printf("\ncertificates (the start region: %s)\n", o.regionGuarantee.c_str());
  const Table ct({{"holds", 5, true}, {"check", 0, true}});
  for (const auto& c : o.checks) ct.row({c.holds ? "yes" : "NO", c.what + ": " + c.detail});
  std::printf("\npredicted per-step time (closed-loop runs from the farthest start points)\n");
  const Table tt({{"controller", 12, true}, {"runs", 5}, {"steps", 6}, {"median ms", 10}, {"mean ms", 10}, {"p99 ms", 10}, {"max ms", 10}, {"budget", 8}});
  tt.header();
  for (const auto& t : o.timing)
    tt.row({t.controller, cell(t.runs), cell(t.steps), cell("%.4f", t.medianMs), cell("%.4f", t.meanMs), cell("%.4f", t.p99Ms), cell("%.4f", t.maxMs),
            t.controller == "designed" ? (t.p99Ms <= r.budgetMs ? "met" : "MISSED") : ""});
  if (!o.notes.empty()) {
    std::printf("\nnotes\n");
    for (const auto& s : o.notes) std::printf("  - %s\n", s.c_str());
  }
  std::printf("\nwrote %s (controllers: %s)\n", out.c_str(), o.hierarchy["controllers"].contains("tmpc") ? "tmpc, designed" : "designed");
  return 0;
}

extern const Command kDesignCommand;
const Command kDesignCommand = {"design", "design SYSTEM --start REGION --budget-ms B [--max-levels L] [--decisions D] [-o FILE]",
       "a hierarchy designed for a start region and a compute budget (docs/design.md)",
       "Designs a Parent-Child hierarchy for the system of SYSTEM (a hierarchy file's \"system\" and\n"
       "\"cost\"; other keys are ignored): the Child first (LQR gain, robust tube), then Parents with\n"
       "slower gains and larger tubes, each with the horizon and blocking that fit the budget, until\n"
       "the top level's feasible region holds every start point. Every choice is checked by the\n"
       "start-up checks of `validate` and printed with its reason; the design is timed in short\n"
       "closed-loop runs. When the region cannot be covered, the command says what would be needed.\n"
       "\n"
       "arguments:\n"
       "  SYSTEM               JSON file with \"system\" and \"cost\"\n"
       "options:\n"
       "  --start REGION       a JSON box '{\"lower\": [...], \"upper\": [...]}' (a degenerate box, such\n"
       "                       as a segment, is allowed) or a CSV file of start points (required)\n"
       "  --budget-ms B        compute budget of one closed-loop step in ms, p99 (required)\n"
       "  --max-levels L       most levels of the stack, the Child included (default 4, at most 12)\n"
       "  --decisions D        decisions per level at most, horizon / blocking (default 30, 4 to 400);\n"
       "                       fewer are tried when a design misses the budget\n"
       "  -o, --output FILE    the hierarchy file written (default out/<SYSTEM name>-designed.json)\n"
       "writes: FILE, a complete hierarchy file with the controllers \"tmpc\" (the conventional TMPC\n"
       "with the shortest horizon that starts everywhere, when there is one) and \"designed\";\n"
       "/simulation/x0_region is the start box (Monte Carlo runs start in it).\n"
       "exit: 1 when no design covers the region within the budget and the level cap.\n",
       {"--start", "--budget-ms", "--max-levels", "--decisions", "-o"},
    cmdDesign};

}  // namespace pcmpc::cli
