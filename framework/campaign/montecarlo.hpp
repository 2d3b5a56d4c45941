#pragma once
// Monte Carlo campaigns: many closed-loop runs per controller over random disturbance
// realisations, on several threads, split into shards and merged again, written incrementally.
//
// Run i of a campaign with seed S uses the disturbance runDisturbance(S, i): uniform in W for even
// i, random vertices of W for odd i, with a seed derived from (S, i) alone. Every controller sees
// the same realisation in run i, and a run's result depends only on (S, i) and the configuration,
// not on the thread, the shard or the order in which runs are done.
#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "config/hierarchy.hpp"
#include "sim/disturbance.hpp"

namespace pcmpc::campaign {

struct CampaignSpec {
  int runs = 200;
  std::uint64_t seed = 0;
  int shardIndex = 0;  ///< 0-based slice index (the CLI's --shard K/N has K = shardIndex + 1)
  int shardCount = 1;  ///< run i belongs to slice i mod shardCount
  int jobs = 1;        ///< worker threads
};

/// The disturbance of run `index` (for sim::makeDisturbance): its kind and derived seed.
sim::DisturbanceSpec runDisturbance(std::uint64_t seed, int index);

/// The start state of run `index`: x0, or with /simulation/x0_region a uniform point of that box
/// from splitmix64 of the campaign seed and the index (the run record holds it as "x0").
Eigen::VectorXd runStart(const config::Simulation& sim, std::uint64_t seed, int index);

/// Identity of a campaign: what must agree for its slices to be merged or a folder resumed.
nlohmann::json campaignIdentity(const nlohmann::json& config, const CampaignSpec& spec,
                                const std::vector<std::string>& controllers, int steps);

struct CampaignOutcome {
  std::vector<nlohmann::json> records;  ///< every run record in DIR (earlier ones included)
  nlohmann::json report;                ///< campaignReport of `records` (also written to DIR/report.json)
  int ranNow = 0;                       ///< runs done by this call
  bool interrupted = false;
};

/// Runs the campaign's slice into `dir`: DIR/campaign.json (identity), DIR/runs.jsonl (one record
/// per controller and run, appended and flushed as each run ends) and DIR/report.json. A folder
/// that already holds records of the same campaign is resumed (done runs are skipped); one that
/// holds another campaign is refused. `setup` is built once (sets, tubes, checks) and only read:
/// each worker thread runs its own config::replicate of it. `progress(done, total)` is called
/// once before the first run (with the runs already done) and after every run.
CampaignOutcome runCampaign(const config::Setup& setup, const nlohmann::json& identity,
                            const CampaignSpec& spec, const std::string& dir, const std::atomic<bool>* interrupted,
                            const std::function<void(int done, int total)>& progress = {});

/// Sorts run records by (run, controller).
void sortRecords(std::vector<nlohmann::json>& records);

/// Reads DIR/runs.jsonl; a torn last line (a campaign killed while writing) is dropped.
std::vector<nlohmann::json> readRecords(const std::string& dir);

/// Per controller: counts of constraint violations, tube violations, infeasible solves and
/// fallbacks, convergence rate, cost distribution (median, p5, p95), split by disturbance kind
/// as well. Deterministic: the same records give the same report whatever their order.
nlohmann::json campaignReport(const nlohmann::json& identity, std::vector<nlohmann::json> records);

/// Merges slices (folders written by runCampaign) of one campaign into `out` (empty: no files).
nlohmann::json mergeCampaigns(const std::vector<std::string>& dirs, const std::string& out);

/// Quantile p in [0, 1] of a sample by linear interpolation between order statistics.
double quantile(std::vector<double> v, double p);

}  // namespace pcmpc::campaign
