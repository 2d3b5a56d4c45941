#include "io/run_json.hpp"

#include <filesystem>
#include <sstream>

#include "hierarchy/stack.hpp"
#include "io/files.hpp"

namespace pcmpc::io {

using Eigen::Index;
using Eigen::VectorXd;
using nlohmann::json;

json toJson(const sim::TimeStats& t) {
  return {{"median", t.median}, {"p95", t.p95}, {"p99", t.p99}, {"max", t.max}, {"mean", t.mean}, {"count", t.count}};
}

json toJson(const sim::RunSummary& s) {
  json tube = json::object(), tubeMax = json::object(), times = json::object(), warm = json::object(),
       residuals = json::object(), infeasiblePer = json::object(), fallbackPer = json::object(),
       deadlinePer = json::object(), unguaranteedPer = json::object(), inflatedPer = json::object(), inflationMax = json::object();
  for (const auto& l : s.levels) {
    tube[l.name] = l.tubeViolations;
    tubeMax[l.name] = l.maxTubeViolation;
    residuals[l.name] = {{"inaccurate_solves", l.inaccurateSolves}, {"max_residual", l.maxResidual}};
    times[l.name] = toJson(l.solveMs);
    if (l.maxWarmStartViolation) warm[l.name] = *l.maxWarmStartViolation;
    infeasiblePer[l.name] = l.infeasible;
    fallbackPer[l.name] = l.fallbacks;
    deadlinePer[l.name] = l.deadlineFallbacks;
    unguaranteedPer[l.name] = l.fallbacksWithoutGuarantee;
    inflatedPer[l.name] = l.inflatedSolves;
    inflationMax[l.name] = l.maxInflation;
  }
  times["per_iteration"] = toJson(s.perIteration);
  // how far each level's tube guarantee is proven (tube/guarantee.hpp): certified, sampled, none
  json guarantees = json::object(), uncertified = json::array(), sampled = json::array();
  for (const auto& g : s.tubeGuarantees) {
    guarantees[g.level] = {{"guarantee", tube::toString(g.guarantee.state)}};
    if (!g.guarantee.note.empty()) guarantees[g.level][g.guarantee.holds() ? "sampled" : "why_not"] = g.guarantee.note;
    if (!g.guarantee.holds()) uncertified.push_back(g.level);
    if (g.guarantee.state == tube::Guarantee::Sampled) sampled.push_back(g.level);
  }
  const json tolerances = {
      {"measure", "distance beyond a facet's hyperplane, max_i (H_i p - h_i) / |H_i|_2"},
      {"constraints", {{"absolute", sim::kViolationTolerance}, {"relative", 0.0}}},
      {"tubes", {{"absolute", hierarchy::kTubeTolerance.absolute},
                 {"relative", hierarchy::kTubeTolerance.relative},
                 {"relative_to", "larger infinity norm of the point and the tube's centre (for a plan in its parent's tube: over the whole plan)"}}},
      {"plan_residual", {{"absolute", hierarchy::kResidualTolerance},
                         {"relative", hierarchy::kResidualTolerance},
                         {"relative_to", "infinity norm of the plan's states"}}}};
  const VectorXd& xf = s.finalState;
  return {{"controller", s.controller},
          {"steps", s.steps},
          {"complete", s.complete},
          {"error", s.error.empty() ? json(nullptr) : json(s.error)},
          {"total_cost", s.totalCost},
          {"converged", s.converged},
          {"nominal_in_terminal_set", s.nominalInTerminal},
          {"input_saturations", s.inputSaturations},
          {"max_input_excess_before_saturation", s.maxInputExcess},
          {"final_state", std::vector<double>(xf.data(), xf.data() + xf.size())},
          {"max_constraint_violation", s.maxConstraintViolation()},
          {"constraint_violation_steps", s.constraintViolationSteps},
          {"state_violation_steps", s.stateViolationSteps},
          {"input_violation_steps", s.inputViolationSteps},
          {"max_state_violation", s.maxStateViolation},
          {"max_input_violation", s.maxInputViolation},
          {"tube_violations", tube},
          {"max_tube_violation", tubeMax},
          {"infeasible_solves", s.infeasibleSolves},
          {"infeasible_solves_per_level", infeasiblePer},
          {"fallbacks", s.fallbacks},
          {"fallbacks_per_level", fallbackPer},
          {"inflated_solves", s.inflatedSolves},
          {"inflated_solves_per_level", inflatedPer},
          {"max_inflation_per_level", inflationMax},
          {"fallbacks_without_guarantee", s.fallbacksWithoutGuarantee},
          {"fallbacks_without_guarantee_per_level", unguaranteedPer},
          {"deadline_fallbacks", s.deadlineFallbacks},
          {"deadline_fallbacks_per_level", deadlinePer},
          {"deadline_iterates_applied", s.deadlineIteratesApplied},
          {"step_latency_ms", {{"p50", s.perIteration.median}, {"p99", s.perIteration.p99}, {"max", s.perIteration.max}}},
          {"async_parent", {{"adopted", s.async.adopted}, {"late", s.async.late}, {"dropped", s.async.dropped},
                            {"synchronous", s.async.synchronous}, {"rejected", s.async.rejected}, {"max_wait_ms", s.async.maxWaitMs}}},
          {"triggered_parent_resolves", s.triggeredParentResolves},
          {"deferred_handovers", s.deferredHandovers},
          {"phase_switch_steps", s.phaseSwitchSteps},
          {"phase_note", s.phaseNote},
          {"warm_start_max_violation", warm},
          {"plan_residuals", residuals},
          {"solve_time_ms", times},
          {"tolerances", tolerances},
          {"tube_guarantees", guarantees},
          {"levels_without_tube_guarantee", uncertified},
          {"levels_with_sampled_tube_guarantee", sampled}};
}

json toJson(const std::vector<plugin::LoadedPlugin>& plugins) {
  json out = json::array();
  for (const auto& p : plugins)
    out.push_back({{"family", plugin::toString(p.family)}, {"name", p.name}, {"path", p.path}, {"version", p.version}, {"sha256", p.sha256}});
  return out;
}

void writeResults(const std::string& dir, const sim::RunResult& r, const std::vector<std::string>& levelNames,
                  const std::vector<plugin::LoadedPlugin>& plugins) {
  namespace fs = std::filesystem;
  const fs::path d = fs::path(dir) / r.summary.controller;
  ensureOutputDirectory(d.string());
  json summary = toJson(r.summary);
  summary["plugins"] = toJson(plugins);
  writeFileAtomic((d / "summary.json").string(), summary.dump(2) + "\n");
  std::ostringstream csv;
  const Index n = r.x.rows();
  const Index m = r.steps.empty() ? 0 : r.steps.front().u.size();
  csv << "k,phase";
  for (Index i = 0; i < n; ++i) csv << ",x" << i + 1;
  for (Index i = 0; i < m; ++i) csv << ",u" << i + 1;
  for (Index i = 0; i < n; ++i) csv << ",z" << i + 1;
  const size_t np = r.steps.empty() ? 0 : r.steps.front().parentZ.size();
  for (size_t l = 0; l < np; ++l)
    for (Index i = 0; i < n; ++i) csv << ",p" << l + 1 << "_z" << i + 1;
  csv << ",stage_cost,cumulative_cost,viol_state,viol_input";
  const size_t nt = r.steps.empty() ? 0 : r.steps.front().tubeViolation.size();
  for (size_t l = 0; l < nt; ++l) csv << ",viol_tube[" << (l < levelNames.size() ? levelNames[l] : std::to_string(l)) << "]";
  for (const auto& ln : levelNames) csv << ",ms[" << ln << "]";
  csv << ",ms_total\n";
  csv.precision(10);
  double cum = 0;
  for (size_t k = 0; k < r.steps.size(); ++k) {
    const auto& s = r.steps[k];
    const VectorXd x = r.x.col(static_cast<Index>(k));
    csv << s.k << "," << s.phaseName();
    for (Index i = 0; i < n; ++i) csv << "," << x(i);
    for (Index i = 0; i < m; ++i) csv << "," << s.u(i);
    for (Index i = 0; i < n; ++i) csv << "," << s.z(i);
    for (const auto& pz : s.parentZ)
      for (Index i = 0; i < n; ++i) csv << "," << pz(i);
    csv << "," << s.stageCost;
    cum += s.stageCost;
    csv << "," << cum << "," << s.stateViolation << "," << s.inputViolation;
    for (size_t l = 0; l < nt; ++l) csv << "," << (l < s.tubeViolation.size() ? s.tubeViolation[l] : 0.0);
    for (size_t l = 0; l < levelNames.size(); ++l) csv << "," << (l < s.levelMs.size() ? s.levelMs[l] : 0.0);
    csv << "," << s.totalMs << "\n";
  }
  writeFileAtomic((d / "trajectory.csv").string(), csv.str());
}

}  // namespace pcmpc::io
