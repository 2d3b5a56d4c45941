#include "campaign/montecarlo.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "io/files.hpp"
#include "io/run_json.hpp"
#include "sets/lp.hpp"
#include "sim/closed_loop.hpp"
#include "util/error.hpp"

namespace pcmpc::campaign {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::string fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// One record per controller and run: what the report counts.
json makeRecord(int index, const sim::DisturbanceSpec& dist, const std::string& controller) {
  return {{"run", index}, {"controller", controller}, {"disturbance", sim::toString(dist.kind)}, {"seed", dist.seed}};
}

json recordFromSummary(json rec, const sim::RunSummary& s) {
  json perLevel = json::object();
  for (const auto& l : s.levels) perLevel[l.name] = l.tubeViolations;
  rec["complete"] = s.complete;
  rec["steps"] = s.steps;
  rec["total_cost"] = s.totalCost;
  rec["constraint_violation_steps"] = s.constraintViolationSteps;
  rec["max_constraint_violation"] = s.maxConstraintViolation();
  rec["state_violation_steps"] = s.stateViolationSteps;
  rec["input_violation_steps"] = s.inputViolationSteps;
  rec["deferred_handovers"] = s.deferredHandovers;
  rec["tube_violations"] = s.tubeViolations();
  rec["tube_violations_per_level"] = perLevel;
  rec["infeasible_solves"] = s.infeasibleSolves;
  rec["fallbacks"] = s.fallbacks;
  rec["deadline_fallbacks"] = s.deadlineFallbacks;
  rec["deadline_iterates_applied"] = s.deadlineIteratesApplied;
  rec["async_plans_adopted"] = s.async.adopted;
  rec["async_plans_late"] = s.async.late;
  rec["async_plans_rejected"] = s.async.rejected;
  rec["inflated_solves"] = s.inflatedSolves;
  rec["fallbacks_without_guarantee"] = s.fallbacksWithoutGuarantee;
  rec["input_saturations"] = s.inputSaturations;
  rec["converged"] = s.converged;
  rec["ms_per_iteration_mean"] = s.perIteration.mean;  // timing (ms_*): not reproducible
  rec["ms_step_latency_max"] = s.perIteration.max;
  return rec;
}

class RecordFile {
 public:
  explicit RecordFile(const std::string& path) : path_(path), out_(path, std::ios::app) {
    if (!out_) throw Error("cannot append to '" + path + "' (is the output folder writable?)");
  }
  void append(const json& rec) {
    const std::lock_guard<std::mutex> lock(m_);
    out_ << rec.dump() << "\n";
    out_.flush();  // a killed campaign keeps every finished run
    if (!out_) throw Error("writing '" + path_ + "' failed (disk full?)");
  }

 private:
  std::string path_;
  std::ofstream out_;
  std::mutex m_;
};

std::string key(const json& rec) { return rec["controller"].get<std::string>() + "#" + std::to_string(rec["run"].get<int>()); }

json campaignFile(const json& identity, const CampaignSpec& spec) {
  return {{"identity", identity}, {"shard", std::to_string(spec.shardIndex + 1) + "/" + std::to_string(spec.shardCount)}};
}

void requireSame(const json& a, const json& b, const std::string& what) {
  if (a == b) return;
  throw Error(what + ": the campaigns differ (" + a.dump() + " vs " + b.dump() + ")");
}

}  // namespace

void sortRecords(std::vector<json>& records) {
  std::sort(records.begin(), records.end(), [](const json& a, const json& b) {
    return std::make_pair(a["run"].get<int>(), a["controller"].get<std::string>()) <
           std::make_pair(b["run"].get<int>(), b["controller"].get<std::string>());
  });
}

sim::DisturbanceSpec runDisturbance(std::uint64_t seed, int index) {
  sim::DisturbanceSpec d;
  d.kind = index % 2 == 0 ? sim::DisturbanceSpec::Kind::Uniform : sim::DisturbanceSpec::Kind::Vertices;
  d.seed = splitmix64(splitmix64(seed) + static_cast<std::uint64_t>(index));
  return d;
}


Eigen::VectorXd runStart(const config::Simulation& sim, std::uint64_t seed, int index) {
  if (!sim.x0Region) return sim.x0;
  const auto& [lo, hi] = *sim.x0Region;
  std::uint64_t z = splitmix64(splitmix64(seed ^ 0x5eedULL) + static_cast<std::uint64_t>(index));
  Eigen::VectorXd x(lo.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    z = splitmix64(z);
    const double u = static_cast<double>(z >> 11) * 0x1.0p-53;  // uniform in [0, 1)
    x(i) = lo(i) + u * (hi(i) - lo(i));
  }
  return x;
}

json campaignIdentity(const json& config, const CampaignSpec& spec, const std::vector<std::string>& controllers, int steps) {
  return {{"config_hash", fnv1a(config.dump())},
          {"runs", spec.runs},
          {"seed", spec.seed},
          {"shards", spec.shardCount},
          {"controllers", controllers},
          {"steps", steps},
          {"disturbances", "run i: uniform in W (even i) or random vertices of W (odd i), seed splitmix64(splitmix64(S) + i)"}};
}

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

std::vector<json> readRecords(const std::string& dir) {
  std::vector<json> out;
  std::ifstream in((fs::path(dir) / "runs.jsonl").string());
  std::string line;
  int lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    if (line.empty()) continue;
    try {
      json j = json::parse(line);
      if (!j.is_object() || !j.contains("run") || !j.contains("controller")) throw Error("not a run record");
      out.push_back(std::move(j));
    } catch (const std::exception& e) {
      if (in.peek() == EOF) {
        spdlog::warn("{}/runs.jsonl:{}: dropping a torn last record (the campaign was killed while writing it)", dir, lineNo);
        break;
      }
      throw Error(dir + "/runs.jsonl:" + std::to_string(lineNo) + ": not a run record (" + e.what() + ")");
    }
  }
  return out;
}

CampaignOutcome runCampaign(const config::Setup& setup, const json& identity, const CampaignSpec& spec,
                            const std::string& dir, const std::atomic<bool>* interrupted,
                            const std::function<void(int, int)>& progress) {
  io::ensureOutputDirectory(dir);
  const fs::path campaignPath = fs::path(dir) / "campaign.json";
  const json mine = campaignFile(identity, spec);
  CampaignOutcome outcome;
  if (fs::exists(campaignPath)) {
    const json theirs = pcmpc::json::readFile(campaignPath.string());
    if (theirs != mine)
      throw Error("'" + dir + "' holds another campaign (" + campaignPath.string() +
                  " differs: other configuration, runs, seed, shard or controllers); choose another folder or remove it");
    outcome.records = readRecords(dir);
  }
  io::writeFileAtomic(campaignPath.string(), mine.dump(2) + "\n");
  {  // rewrite the record file without a torn last line before appending to it
    std::string text;
    for (const auto& r : outcome.records) text += r.dump() + "\n";
    io::writeFileAtomic((fs::path(dir) / "runs.jsonl").string(), text);
  }
  std::set<std::string> done;
  for (const auto& r : outcome.records) done.insert(key(r));
  const std::vector<std::string> controllers = identity["controllers"].get<std::vector<std::string>>();
  std::vector<int> todo;
  int sliceSize = 0;
  for (int i = spec.shardIndex; i < spec.runs; i += spec.shardCount) {
    ++sliceSize;
    bool all = true;
    for (const auto& c : controllers) all = all && done.count(c + "#" + std::to_string(i));
    if (!all) todo.push_back(i);
  }
  if (!outcome.records.empty())
    spdlog::info("{}: resuming, {} of {} runs of this slice already done", dir, sliceSize - static_cast<int>(todo.size()), sliceSize);

  RecordFile file((fs::path(dir) / "runs.jsonl").string());
  std::mutex m;
  std::vector<json> fresh;
  std::atomic<int> next{0}, finished{sliceSize - static_cast<int>(todo.size())};
  std::exception_ptr firstError;
  const int jobs = std::max(1, std::min(spec.jobs, static_cast<int>(todo.size())));
  // The design (sets, tubes, checks) was built once; each thread runs replicas of the controllers
  // (own solvers and workspaces) over the same read-only sets and models.
  std::vector<config::Setup> setups;
  const auto tr = std::chrono::steady_clock::now();
  for (int j = 0; j < jobs; ++j) setups.push_back(config::replicate(setup));
  spdlog::info("montecarlo: {} replica(s) of the design made in {:.3f} ms (no set recomputed)", jobs,
               std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tr).count());
  if (progress) progress(finished.load(), sliceSize);  // the runs done before (resumed campaign)
  auto worker = [&](config::Setup& s) {
    try {
      for (;;) {
        if (interrupted && interrupted->load()) return;
        const int t = next++;
        if (t >= static_cast<int>(todo.size())) return;
        const int index = todo[static_cast<size_t>(t)];
        const sim::DisturbanceSpec dist = runDisturbance(spec.seed, index);
        const Eigen::MatrixXd w = sim::makeDisturbance(dist, s.system.W, s.simulation.steps, s.baseDirectory);
        std::vector<json> recs;
        for (auto& c : s.controllers) {
          if (done.count(c.name + "#" + std::to_string(index))) continue;
          json rec = makeRecord(index, dist, c.name);
          const Eigen::VectorXd x0 = runStart(s.simulation, spec.seed, index);
          if (s.simulation.x0Region) rec["x0"] = std::vector<double>(x0.data(), x0.data() + x0.size());
          try {
            const sim::RunResult r = sim::runClosedLoop(*c.controller, s.system, x0, w, interrupted);
            if (!r.summary.error.empty()) {
              rec["complete"] = false;
              rec["error"] = r.summary.error;
            } else if (!r.summary.complete) {
              return;  // interrupted: this run is redone when the campaign resumes
            } else {
              rec = recordFromSummary(std::move(rec), r.summary);
            }
          } catch (const Error& e) {  // a fault of this run (plugin, numerics): recorded, the campaign goes on
            rec["complete"] = false;
            rec["error"] = e.what();
            spdlog::warn("{} run {}: {}", c.name, index, e.what());
          }
          recs.push_back(std::move(rec));
        }
        for (const auto& r : recs) file.append(r);
        {
          const std::lock_guard<std::mutex> lock(m);
          fresh.insert(fresh.end(), recs.begin(), recs.end());
        }
        const int f = ++finished;
        if (progress) progress(f, sliceSize);
      }
    } catch (...) {
      const std::lock_guard<std::mutex> lock(m);
      if (!firstError) firstError = std::current_exception();
    }
  };
  if (jobs == 1) {
    worker(setups.front());
  } else {
    std::vector<std::thread> threads;
    for (int j = 0; j < jobs; ++j)
      threads.emplace_back([&worker, &s = setups[static_cast<size_t>(j)]] {
        worker(s);
        sets::releaseThreadLpResources();
      });
    for (auto& t : threads) t.join();
  }
  if (firstError) std::rethrow_exception(firstError);
  outcome.ranNow = finished - (sliceSize - static_cast<int>(todo.size()));
  outcome.records.insert(outcome.records.end(), fresh.begin(), fresh.end());
  outcome.interrupted = interrupted && interrupted->load();
  outcome.report = campaignReport(identity, outcome.records);
  outcome.report["shard"] = mine["shard"];
  io::writeFileAtomic((fs::path(dir) / "report.json").string(), outcome.report.dump(2) + "\n");
  return outcome;
}

json campaignReport(const json& identity, std::vector<json> records) {
  sortRecords(records);
  const int runs = identity["runs"].get<int>();
  json report = {{"identity", identity}, {"controllers", json::object()}, {"timing_ms_per_iteration", json::object()}};
  std::set<int> seen;
  bool allComplete = true;
  for (const auto& name : identity["controllers"]) {
    const std::string c = name.get<std::string>();
    // counts over a group of records (all, or one disturbance kind)
    auto summarise = [&](const std::string& kind) {
      int n = 0, complete = 0, errors = 0, cvRuns = 0, cvSteps = 0, tube = 0, tubeRuns = 0, infeasible = 0, infRuns = 0,
          fallbacks = 0, fbRuns = 0, converged = 0, saturations = 0, stateSteps = 0, inputSteps = 0, deferred = 0,
          deadlineFallbacks = 0, deadlineIterates = 0, asyncAdopted = 0, asyncLate = 0, asyncRejected = 0,
          inflated = 0, unguaranteed = 0;
      double maxViol = 0;
      std::vector<double> costs;
      json perLevel = json::object();
      std::vector<int> failedRuns;
      for (const auto& r : records) {
        if (r["controller"] != c || (!kind.empty() && r["disturbance"] != kind)) continue;
        ++n;
        if (r.contains("error")) {
          ++errors;
          failedRuns.push_back(r["run"].get<int>());
          continue;
        }
        ++complete;
        const int cv = r["constraint_violation_steps"].get<int>();
        cvSteps += cv;
        cvRuns += cv > 0;
        maxViol = std::max(maxViol, r["max_constraint_violation"].get<double>());
        tube += r["tube_violations"].get<int>();
        tubeRuns += r["tube_violations"].get<int>() > 0;
        for (const auto& [level, v] : r["tube_violations_per_level"].items())
          perLevel[level] = perLevel.value(level, 0) + v.get<int>();
        infeasible += r["infeasible_solves"].get<int>();
        infRuns += r["infeasible_solves"].get<int>() > 0;
        fallbacks += r["fallbacks"].get<int>();
        fbRuns += r["fallbacks"].get<int>() > 0;
        saturations += r["input_saturations"].get<int>();
        stateSteps += r.value("state_violation_steps", 0);  // absent in records of older versions
        inputSteps += r.value("input_violation_steps", 0);
        deferred += r.value("deferred_handovers", 0);
        deadlineFallbacks += r.value("deadline_fallbacks", 0);
        deadlineIterates += r.value("deadline_iterates_applied", 0);
        asyncAdopted += r.value("async_plans_adopted", 0);
        asyncRejected += r.value("async_plans_rejected", 0);
        inflated += r.value("inflated_solves", 0);
        unguaranteed += r.value("fallbacks_without_guarantee", 0);
        asyncLate += r.value("async_plans_late", 0);
        converged += r["converged"].get<bool>();
        costs.push_back(r["total_cost"].get<double>());
      }
      json j = {{"runs", n},
                {"complete_runs", complete},
                {"failed_runs", errors},
                {"runs_with_constraint_violations", cvRuns},
                {"constraint_violation_steps", cvSteps},
                {"state_violation_steps", stateSteps},
                {"input_violation_steps", inputSteps},
                {"max_constraint_violation", maxViol},
                {"tube_violations", tube},
                {"runs_with_tube_violations", tubeRuns},
                {"tube_violations_per_level", perLevel},
                {"infeasible_solves", infeasible},
                {"runs_with_infeasible_solves", infRuns},
                {"fallbacks", fallbacks},
                {"runs_with_fallbacks", fbRuns},
                {"deadline_fallbacks", deadlineFallbacks},
                {"deadline_iterates_applied", deadlineIterates},
                {"async_plans_adopted", asyncAdopted},
                {"async_plans_rejected", asyncRejected},
                {"inflated_solves", inflated},
                {"fallbacks_without_guarantee", unguaranteed},
                {"async_plans_late", asyncLate},
                {"input_saturations", saturations},
                {"deferred_handovers", deferred},
                {"convergence_rate", complete ? static_cast<double>(converged) / complete : 0.0}};
      if (!costs.empty())
        j["cost"] = {{"median", quantile(costs, 0.5)}, {"p5", quantile(costs, 0.05)}, {"p95", quantile(costs, 0.95)},
                     {"min", *std::min_element(costs.begin(), costs.end())},
                     {"max", *std::max_element(costs.begin(), costs.end())}};
      if (!failedRuns.empty()) j["failed_run_indices"] = failedRuns;
      return j;
    };
    json cj = summarise("");
    cj["by_disturbance"] = {{"uniform", summarise("uniform")}, {"vertices", summarise("vertices")}};
    allComplete = allComplete && cj["runs"].get<int>() == runs;
    report["controllers"][c] = cj;
    std::vector<double> ms;
    for (const auto& r : records)
      if (r["controller"] == c && r.contains("ms_per_iteration_mean")) ms.push_back(r["ms_per_iteration_mean"].get<double>());
    double latency = 0.0;
    for (const auto& r : records)
      if (r["controller"] == c) latency = std::max(latency, r.value("ms_step_latency_max", 0.0));
    report["timing_ms_per_iteration"][c] = {{"median_of_run_means", quantile(ms, 0.5)}, {"p95_of_run_means", quantile(ms, 0.95)},
                                            {"max_step_latency", latency}};
  }
  for (const auto& r : records) seen.insert(r["run"].get<int>());
  report["runs_done"] = static_cast<int>(seen.size());
  report["complete"] = allComplete;
  return report;
}

json mergeCampaigns(const std::vector<std::string>& dirs, const std::string& out) {
  if (dirs.empty()) throw Error("merge: name at least one campaign folder");
  json identity;
  std::set<std::string> shards;
  std::map<std::string, json> byKey;
  for (const auto& d : dirs) {
    const fs::path cp = fs::path(d) / "campaign.json";
    if (!fs::exists(cp)) throw Error("merge: '" + d + "' is not a campaign folder (no campaign.json)");
    const json c = pcmpc::json::readFile(cp.string());
    if (!c.contains("identity") || !c.contains("shard")) throw Error("merge: " + cp.string() + " lacks identity or shard");
    if (identity.is_null()) identity = c["identity"];
    requireSame(identity, c["identity"], "merge: '" + d + "' does not belong to the campaign of '" + dirs.front() + "'");
    shards.insert(c["shard"].get<std::string>());
    for (auto& r : readRecords(d)) {
      const std::string k = key(r);
      const auto it = byKey.find(k);
      if (it == byKey.end()) {
        byKey.emplace(k, std::move(r));
      } else if (it->second.value("total_cost", 0.0) != r.value("total_cost", 0.0) ||
                 it->second.contains("error") != r.contains("error")) {
        throw Error("merge: run " + std::to_string(r["run"].get<int>()) + " of " + r["controller"].get<std::string>() +
                    " appears twice with different results (in '" + d + "')");
      }
    }
  }
  std::vector<json> records;
  for (auto& [k, r] : byKey) records.push_back(std::move(r)), (void)k;
  json report = campaignReport(identity, records);
  const int n = identity["shards"].get<int>();
  std::vector<std::string> missing;
  for (int k = 1; k <= n; ++k) {
    const std::string s = std::to_string(k) + "/" + std::to_string(n);
    if (!shards.count(s)) missing.push_back(s);
  }
  report["merged_shards"] = std::vector<std::string>(shards.begin(), shards.end());
  report["missing_shards"] = missing;
  if (!out.empty()) {
    io::ensureOutputDirectory(out);
    sortRecords(records);
    std::string text;
    for (const auto& r : records) text += r.dump() + "\n";
    io::writeFileAtomic((fs::path(out) / "runs.jsonl").string(), text);
    io::writeFileAtomic((fs::path(out) / "report.json").string(), report.dump(2) + "\n");
  }
  return report;
}

}  // namespace pcmpc::campaign
