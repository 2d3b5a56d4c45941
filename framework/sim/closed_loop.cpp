#include "sim/closed_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "util/error.hpp"

namespace pcmpc::sim {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using nlohmann::json;

MatrixXd makeDisturbance(const json& spec, const sets::Polytope& W, int steps, const std::string& baseDirectory) {
  const std::string kind = spec.value("kind", "uniform");
  const auto bb = W.boundingBox();
  const Index n = W.dim();
  MatrixXd w = MatrixXd::Zero(n, steps);
  std::mt19937_64 rng(spec.value("seed", std::uint64_t{0}));
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  if (kind == "zero") return w;
  if (kind == "uniform" || kind == "vertices") {
    for (int k = 0; k < steps; ++k)
      for (Index i = 0; i < n; ++i) {
        const double t = kind == "uniform" ? ud(rng) : (ud(rng) < 0.5 ? 0.0 : 1.0);
        w(i, k) = bb.first(i) + t * (bb.second(i) - bb.first(i));
      }
    return w;
  }
  if (kind == "file") {
    std::string path = spec.at("file").get<std::string>();
    if (!path.empty() && path[0] != '/' && !baseDirectory.empty()) path = baseDirectory + "/" + path;
    std::ifstream in(path);
    if (!in) throw Error("/simulation/disturbance/file: cannot open '" + path + "'");
    std::string line;
    int k = 0, lineNo = 0;
    while (k < steps && std::getline(in, line)) {
      ++lineNo;
      if (line.empty() || line[0] == '#') continue;
      std::stringstream ss(line);
      std::string cell;
      std::vector<double> vals;
      while (std::getline(ss, cell, ',')) {
        try {
          vals.push_back(std::stod(cell));
        } catch (const std::out_of_range&) {
          throw Error(path + ":" + std::to_string(lineNo) + ": '" + cell + "' is out of range for a double");
        } catch (const std::exception&) {
          if (k == 0 && vals.empty()) break;  // a header line
          throw Error(path + ":" + std::to_string(lineNo) + ": '" + cell + "' is not a number");
        }
        if (!std::isfinite(vals.back()))
          throw Error(path + ":" + std::to_string(lineNo) + ": '" + cell + "' is not a finite number");
      }
      if (vals.empty()) continue;
      if (static_cast<Index>(vals.size()) != n)
        throw Error(path + ":" + std::to_string(lineNo) + ": expected " + std::to_string(n) + " columns (one per state), got " +
                    std::to_string(vals.size()));
      for (Index i = 0; i < n; ++i) w(i, k) = vals[static_cast<size_t>(i)];
      ++k;
    }
    if (k < steps)
      throw Error(path + ": holds " + std::to_string(k) + " disturbance rows, the run needs " + std::to_string(steps));
    return w;
  }
  throw Error("/simulation/disturbance/kind: unknown kind '" + kind + "'");
}

json timeStats(std::vector<double> v) {
  if (v.empty()) return {{"median", 0.0}, {"p95", 0.0}, {"p99", 0.0}, {"max", 0.0}, {"mean", 0.0}, {"count", 0}};
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<size_t>(std::floor(p * (v.size() - 1) + 0.5)))]; };
  double sum = 0;
  for (double x : v) sum += x;
  return {{"median", q(0.5)}, {"p95", q(0.95)}, {"p99", q(0.99)}, {"max", v.back()}, {"mean", sum / v.size()}, {"count", v.size()}};
}

RunResult runClosedLoop(hierarchy::StackController& c, const design::System& sys, const VectorXd& x0, const MatrixXd& w,
                        const std::atomic<bool>* interrupted, const std::function<void(int)>& progress) {
  RunResult r;
  r.controller = c.name();
  c.reset();
  const int steps = static_cast<int>(w.cols());
  r.x.resize(x0.size(), steps + 1);
  r.x.col(0) = x0;
  auto data = sys.model->createData();
  double cost = 0.0, maxExcess = 0.0, maxStateViol = 0.0, maxInputViol = 0.0;
  int k = 0, saturations = 0, violationSteps = 0, stateSteps = 0, inputSteps = 0;
  const auto ub = sys.U.boundingBox();
  try {
  for (; k < steps; ++k) {
    if (interrupted && interrupted->load()) break;
    const VectorXd x = r.x.col(k);
    hierarchy::StepRecord rec = c.step(k, x);
    // the guarantees are x_k in X and u_k in U for the input the controller commands: measured
    // before the actuator's saturation, which is counted on its own
    rec.stateViolation = std::max(0.0, sys.X.distance(x));
    rec.inputViolation = std::max(0.0, sys.U.distance(rec.u));
    stateSteps += rec.stateViolation > kViolationTolerance;
    inputSteps += rec.inputViolation > kViolationTolerance;
    violationSteps += std::max(rec.stateViolation, rec.inputViolation) > kViolationTolerance;
    maxStateViol = std::max(maxStateViol, rec.stateViolation);
    maxInputViol = std::max(maxInputViol, rec.inputViolation);
    // actuator saturation: the applied input is kept in the box U, and every saturation is counted
    const VectorXd uc = rec.u.cwiseMax(ub.first).cwiseMin(ub.second);
    const double excess = (rec.u - uc).lpNorm<Eigen::Infinity>();
    if (excess > 1e-9) {
      ++saturations;
      maxExcess = std::max(maxExcess, excess);
      rec.u = uc;
    }
    // paper eq. (cost_linear): sum x'Qx + u'Ru of the actual system
    rec.stageCost = x.dot(sys.Q * x) + rec.u.dot(sys.R * rec.u);
    cost += rec.stageCost;
    sys.model->calc(*data, x, rec.u);
    r.x.col(k + 1) = data->xnext + w.col(k);  // the real plant: nominal model plus disturbance
    if (!r.x.col(k + 1).allFinite()) throw Error("the state became non-finite");
    r.steps.push_back(std::move(rec));
    if (progress) progress(k + 1);
  }
  } catch (const Error& e) {  // a fault ends this run; the steps done so far are kept and reported
    r.error = "step " + std::to_string(k) + ": " + e.what();
    spdlog::error("{}: {}", c.name(), r.error);
  }
  r.complete = k == steps;
  const VectorXd xf = r.x.col(k);
  const double finalViol = std::max(0.0, sys.X.distance(xf));  // the state the last input led to
  maxStateViol = std::max(maxStateViol, finalViol);
  stateSteps += finalViol > kViolationTolerance;
  violationSteps += finalViol > kViolationTolerance;
  json tube = json::object(), tubeMax = json::object(), times = json::object(), warm = json::object(),
       residuals = json::object();
  int infeasible = 0, fallbacks = 0, deadlineFallbacks = 0, deadlineIterates = 0;
  int asyncAdopted = 0, asyncLate = 0, asyncDropped = 0, asyncSynchronous = 0;
  double asyncWait = 0.0;
  std::vector<double> total;
  for (const auto& s : r.steps) total.push_back(s.totalMs);
  for (const auto& st : c.stats()) {
    tube[st.name] = st.tubeViolations;
    tubeMax[st.name] = st.maxTubeViolation;
    residuals[st.name] = {{"inaccurate_solves", st.inaccurateSolves}, {"max_residual", st.maxResidual}};
    times[st.name] = timeStats(st.solveMs);
    if (std::isfinite(st.maxWarmStartViolation)) warm[st.name] = st.maxWarmStartViolation;
    infeasible += st.infeasible;
    fallbacks += st.fallbacks;
    deadlineFallbacks += st.deadlineFallbacks;
    deadlineIterates += st.deadlineIterates;
    asyncAdopted += st.asyncAdopted;
    asyncLate += st.asyncLate;
    asyncDropped += st.asyncDropped;
    asyncSynchronous += st.asyncSynchronous;
    asyncWait = std::max(asyncWait, st.asyncMaxWaitMs);
  }
  times["per_iteration"] = timeStats(total);
  json infeasiblePer = json::object(), fallbackPer = json::object(), deadlinePer = json::object();
  for (const auto& st : c.stats()) {
    infeasiblePer[st.name] = st.infeasible;
    fallbackPer[st.name] = st.fallbacks;
    deadlinePer[st.name] = st.deadlineFallbacks;
  }
  // which levels' tube guarantees hold (an LP certificate, for the error dynamics the level has)
  json guarantees = json::object(), uncertified = json::array();
  auto addGuarantee = [&](const hierarchy::LevelSpec& sp) {
    guarantees[sp.name] = {{"tube_guaranteed", sp.tube.guaranteed}};
    if (!sp.tube.guaranteed) {
      guarantees[sp.name]["why_not"] = sp.tube.guaranteeNote;
      uncertified.push_back(sp.name);
    }
  };
  for (int l = 0; l < c.numLevels(); ++l) addGuarantee(c.level(l).spec());
  if (c.secondary()) addGuarantee(c.secondary()->spec());
  const json tolerances = {
      {"measure", "distance beyond a facet's hyperplane, max_i (H_i p - h_i) / |H_i|_2"},
      {"constraints", {{"absolute", kViolationTolerance}, {"relative", 0.0}}},
      {"tubes", {{"absolute", hierarchy::kTubeTolerance.absolute},
                 {"relative", hierarchy::kTubeTolerance.relative},
                 {"relative_to", "larger infinity norm of the point and the tube's centre (for a plan in its parent's tube: over the whole plan)"}}},
      {"plan_residual", {{"absolute", hierarchy::kResidualTolerance},
                         {"relative", hierarchy::kResidualTolerance},
                         {"relative_to", "infinity norm of the plan's states"}}}};
  r.summary = {{"controller", r.controller},
               {"steps", k},
               {"complete", r.complete},
               {"error", r.error.empty() ? json(nullptr) : json(r.error)},
               {"total_cost", cost},
               {"converged", c.converged(xf, sys.W)},
               {"nominal_in_terminal_set", !r.steps.empty() && c.nominalInTerminal(r.steps.back().z)},
               {"input_saturations", saturations},
               {"max_input_excess_before_saturation", maxExcess},
               {"final_state", std::vector<double>(xf.data(), xf.data() + xf.size())},
               {"max_constraint_violation", std::max(maxStateViol, maxInputViol)},
               {"constraint_violation_steps", violationSteps},
               {"state_violation_steps", stateSteps},
               {"input_violation_steps", inputSteps},
               {"max_state_violation", maxStateViol},
               {"max_input_violation", maxInputViol},
               {"tube_violations", tube},
               {"max_tube_violation", tubeMax},
               {"infeasible_solves", infeasible},
               {"infeasible_solves_per_level", infeasiblePer},
               {"fallbacks", fallbacks},
               {"fallbacks_per_level", fallbackPer},
               {"deadline_fallbacks", deadlineFallbacks},
               {"deadline_fallbacks_per_level", deadlinePer},
               {"deadline_iterates_applied", deadlineIterates},
               {"step_latency_ms", {{"p50", times["per_iteration"]["median"]}, {"p99", times["per_iteration"]["p99"]},
                                    {"max", times["per_iteration"]["max"]}}},
               {"async_parent", {{"adopted", asyncAdopted}, {"late", asyncLate}, {"dropped", asyncDropped},
                                 {"synchronous", asyncSynchronous}, {"max_wait_ms", asyncWait}}},
               {"triggered_parent_resolves", c.triggeredResolves()},
               {"deferred_handovers", c.deferredHandovers()},
               {"phase_switch_steps", c.phaseSwitchSteps()},
               {"warm_start_max_violation", warm},
               {"plan_residuals", residuals},
               {"solve_time_ms", times},
               {"tolerances", tolerances},
               {"tube_guarantees", guarantees},
               {"levels_without_tube_guarantee", uncertified}};
  return r;
}

void ensureOutputDirectory(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw Error("cannot create output folder '" + dir + "': " + ec.message());
  const fs::path probe = fs::path(dir) / ".pcmpc-write-test";
  FILE* f = std::fopen(probe.c_str(), "w");
  if (!f) throw Error("output folder '" + dir + "' is not writable");
  std::fclose(f);
  fs::remove(probe, ec);
}

void writeFileAtomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw Error("cannot write '" + tmp + "' (is the output folder writable?)");
    out << text;
    out.flush();
    if (!out) throw Error("writing '" + tmp + "' failed (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error("cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
}

void writeResults(const std::string& dir, const RunResult& r, const std::vector<std::string>& levelNames) {
  namespace fs = std::filesystem;
  const fs::path d = fs::path(dir) / r.controller;
  ensureOutputDirectory(d.string());
  writeFileAtomic((d / "summary.json").string(), r.summary.dump(2) + "\n");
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

}  // namespace pcmpc::sim
