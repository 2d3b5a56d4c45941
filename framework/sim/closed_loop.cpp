#include "sim/closed_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "util/error.hpp"

namespace pcmpc::sim {

using Eigen::MatrixXd;
using Eigen::VectorXd;

TimeStats timeStats(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<size_t>(std::floor(p * (v.size() - 1) + 0.5)))]; };
  double sum = 0;
  for (double x : v) sum += x;
  TimeStats t;
  t.median = q(0.5);
  t.p95 = q(0.95);
  t.p99 = q(0.99);
  t.max = v.back();
  t.mean = sum / v.size();
  t.count = v.size();
  return t;
}

RunResult runClosedLoop(hierarchy::Controller& c, const design::System& sys, const VectorXd& x0, const MatrixXd& w,
                        const std::atomic<bool>* interrupted, const std::function<void(int)>& progress) {
  RunResult r;
  RunSummary& s = r.summary;
  s.controller = c.name();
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
    hierarchy::StepRecord rec;
    c.step(k, x, rec);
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
    s.error = "step " + std::to_string(k) + ": " + e.what();
    spdlog::error("{}: {}", c.name(), s.error);
  }
  s.complete = k == steps;
  const VectorXd xf = r.x.col(k);
  const double finalViol = std::max(0.0, sys.X.distance(xf));  // the state the last input led to
  maxStateViol = std::max(maxStateViol, finalViol);
  stateSteps += finalViol > kViolationTolerance;
  violationSteps += finalViol > kViolationTolerance;
  s.steps = k;
  s.totalCost = cost;
  s.converged = c.converged(xf, sys.W);
  s.nominalInTerminal = !r.steps.empty() && c.nominalInTerminal(r.steps.back().z);
  s.phaseNote = c.phaseNote();
  s.inputSaturations = saturations;
  s.maxInputExcess = maxExcess;
  s.finalState = xf;
  s.constraintViolationSteps = violationSteps;
  s.stateViolationSteps = stateSteps;
  s.inputViolationSteps = inputSteps;
  s.maxStateViolation = maxStateViol;
  s.maxInputViolation = maxInputViol;
  for (const auto& st : c.stats()) {
    LevelSummary l;
    l.name = st.name;
    l.tubeViolations = st.tubeViolations;
    l.maxTubeViolation = st.maxTubeViolation;
    l.inaccurateSolves = st.inaccurateSolves;
    l.maxResidual = st.maxResidual;
    l.infeasible = st.infeasible;
    l.fallbacks = st.fallbacks;
    l.deadlineFallbacks = st.deadlineFallbacks;
    l.fallbacksWithoutGuarantee = st.fallbacksWithoutGuarantee;
    l.inflatedSolves = st.inflatedSolves;
    l.maxInflation = st.maxInflation;
    l.solveMs = timeStats(st.solveMs);
    if (std::isfinite(st.maxWarmStartViolation)) l.maxWarmStartViolation = st.maxWarmStartViolation;
    s.levels.push_back(std::move(l));
    s.infeasibleSolves += st.infeasible;
    s.fallbacks += st.fallbacks;
    s.deadlineFallbacks += st.deadlineFallbacks;
    s.fallbacksWithoutGuarantee += st.fallbacksWithoutGuarantee;
    s.inflatedSolves += st.inflatedSolves;
    s.deadlineIteratesApplied += st.deadlineIterates;
    s.async.adopted += st.asyncAdopted;
    s.async.late += st.asyncLate;
    s.async.dropped += st.asyncDropped;
    s.async.synchronous += st.asyncSynchronous;
    s.async.rejected += st.asyncRejected;
    s.async.maxWaitMs = std::max(s.async.maxWaitMs, st.asyncMaxWaitMs);
  }
  std::vector<double> total;
  for (const auto& st : r.steps) total.push_back(st.totalMs);
  s.perIteration = timeStats(std::move(total));
  s.triggeredParentResolves = c.triggeredResolves();
  s.deferredHandovers = c.deferredHandovers();
  s.phaseSwitchSteps = c.phaseSwitchSteps();
  s.tubeGuarantees = c.tubeGuarantees();
  return r;
}

}  // namespace pcmpc::sim
