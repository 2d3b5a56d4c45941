// pcmpc merge (cli/command.hpp: the command table, the arguments).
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
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

int cmdMerge(const Args& a) {
  std::vector<std::string> dirs;
  if (!a.config.empty()) dirs.push_back(a.config);
  dirs.insert(dirs.end(), a.extra.begin(), a.extra.end());
  json::Json report;
  try {
    report = campaign::mergeCampaigns(dirs, a.out);
  } catch (const json::Json::exception& e) {  // a hand-edited or foreign campaign.json / runs.jsonl
    throw Error("merge: a campaign file has an unexpected structure: " + std::string(e.what()));
  }
  std::printf("merged %zu folder(s), shards %s\n", dirs.size(), report["merged_shards"].dump().c_str());
  printCampaign(report);
  if (!report["missing_shards"].empty()) std::printf("missing shards: %s\n", report["missing_shards"].dump().c_str());
  if (!a.out.empty()) std::printf("results in %s\n", a.out.c_str());
  return 0;
}

extern const Command kMergeCommand;
const Command kMergeCommand = {"merge", "merge DIR... [-o OUT]", "combine the shards of one campaign into one report",
       "Combines the folders of the shards of one Monte Carlo campaign (`montecarlo --shard K/N`)\n"
       "into the report the whole campaign would have written, prints its table and lists missing\n"
       "shards. Folders of another campaign are refused.\n"
       "\n"
       "arguments:\n"
       "  DIR...               campaign folders (at least one)\n"
       "options:\n"
       "  -o, --output OUT     also write OUT/runs.jsonl and OUT/report.json\n"
       "writes: stdout, and OUT/{runs.jsonl,report.json} with -o.\n",
       {"-o"},
    cmdMerge};

}  // namespace pcmpc::cli
