#include "hierarchy/stack.hpp"

#include <spdlog/spdlog.h>

#include <chrono>

#include "util/error.hpp"

namespace pcmpc::hierarchy {

using Eigen::VectorXd;

namespace {
// Largest distance of the states of `lower` at times k..k+N (N its horizon) beyond the tube
// z^up_j (+) E around `upper`'s states (paper eq. state2 / Theorem 1), and whether any exceeds the
// tolerance.
std::pair<double, bool> planOutsideTube(const Plan& lower, const Plan& upper, const sets::Polytope& E, long k) {
  // round-off of a solved plan scales with the plan's largest state, not with each state's own
  const long last = std::min(lower.lastState(), upper.lastState());
  if (last < k) return {0.0, false};
  const long n = static_cast<long>(last - k + 1);
  const double scale = std::max(lower.z.middleCols(k - lower.k0, n).lpNorm<Eigen::Infinity>(),
                                upper.z.middleCols(k - upper.k0, n).lpNorm<Eigen::Infinity>());
  const VectorXd ref = VectorXd::Constant(1, scale);
  double worst = 0.0;
  bool out = false;
  for (long t = k; t <= last; ++t) {
    const double d = E.distance(lower.z.col(t - lower.k0) - upper.z.col(t - upper.k0));
    worst = std::max(worst, d);
    out = out || d > kTubeTolerance.at(ref, ref);
  }
  return {worst, out};
}
}  // namespace

StackController::StackController(std::string name, std::vector<LevelSpec> levels, std::optional<LevelSpec> secondary)
    : name_(std::move(name)) {
  if (levels.empty()) throw Error(name_ + ": a controller needs at least one level");
  for (auto& l : levels) levels_.emplace_back(std::move(l));
  if (secondary) secondary_.emplace(std::move(*secondary));
  reset();
}

StackController StackController::replica() const {
  StackController copy(*this);
  for (size_t l = 0; l < levels_.size(); ++l) copy.levels_[l] = levels_[l].replica();
  if (secondary_) copy.secondary_.emplace(secondary_->replica());
  copy.reset();
  return copy;
}

void StackController::reset() {
  for (auto& l : levels_) l.reset();
  if (secondary_) secondary_->reset();
  plans_.assign(levels_.size(), Plan{});
  secondaryPlan_ = Plan{};
  lastSolve_.assign(levels_.size(), -1);
  stats_.assign(levels_.size() + (secondary_ ? 1 : 0), LevelStats{});
  for (size_t l = 0; l < levels_.size(); ++l) stats_[l].name = levels_[l].spec().name;
  if (secondary_) stats_.back().name = secondary_->spec().name;
  switches_.clear();
  top_ = static_cast<int>(levels_.size()) - 1;
  inSecondary_ = false;
  handoverPending_ = false;
  deferredHandovers_ = 0;
  forceAll_ = false;
  triggered_ = 0;
}

bool StackController::nominalInTerminal(const VectorXd& z) const {
  const LevelSpec& s = secondary_ ? secondary_->spec() : levels_.front().spec();
  return s.terminal && s.terminal->contains(z, 1e-6);
}

bool StackController::converged(const VectorXd& x, const sets::Polytope& W) const {
  const LevelSpec& s = secondary_ ? secondary_->spec() : levels_.front().spec();
  if (!s.terminal) return false;
  const Eigen::Index n = x.size();
  VectorXd r(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const VectorXd e = VectorXd::Unit(n, i);
    r(i) = std::max(s.tube.support->support(e), s.tube.support->support(-e)) + std::max(W.support(e), W.support(-e));
  }
  return !s.terminal->intersect(sets::Polytope::box(x - r, x + r)).isEmpty(1e-9);
}

namespace {
void countResidual(LevelStats& st, const LevelResult& r) {
  st.maxResidual = std::max(st.maxResidual, r.residual);
  if (r.solved && r.residual > kResidualTolerance * (1.0 + r.plan.z.lpNorm<Eigen::Infinity>())) ++st.inaccurateSolves;
}
}  // namespace

LevelRequest StackController::secondaryRequest(long k, const VectorXd& x, const Plan& previous) const {
  LevelRequest req;
  req.k = k;
  req.anchor = x;
  req.previous = &previous;
  if (previous.covers(k, 0)) req.warmStartState = previous.state(k);
  return req;
}

StepRecord StackController::step(long k, const VectorXd& x) {
  const auto t0 = std::chrono::steady_clock::now();
  StepRecord rec;
  rec.k = k;
  rec.levelMs.assign(stats_.size(), 0.0);
  rec.tubeViolation.assign(levels_.size(), 0.0);
  const LevelSpec& child = levels_.front().spec();

  // Tube check of the Child (or secondary): x_k in z_{k|k-1} (+) E_0 (paper Theorem 2's premise).
  const Plan& lowPlan = inSecondary_ ? secondaryPlan_ : plans_.front();
  const size_t lowIdx = inSecondary_ ? stats_.size() - 1 : 0;
  if (lowPlan.valid() && lowPlan.covers(k, 0)) {
    const VectorXd zc = lowPlan.state(k);
    const double d = child.tube.polytope.distance(x - zc);
    rec.tubeViolation.front() = std::max(0.0, d);
    if (d > kTubeTolerance.at(x, zc)) {
      LevelStats& st = stats_[lowIdx];
      ++st.tubeViolations;
      st.maxTubeViolation = std::max(st.maxTubeViolation, d);
      spdlog::debug("{}: k={} the state left the Child tube by {:.3g}", name_, k, d);
      if (!inSecondary_ && top_ > 0 && trigger_ == ResolveTrigger::TubeExit) {
        forceAll_ = true;  // the Child invokes the Parent to re-solve
        ++triggered_;
      }
    }
  }

  // Hand-over (paper section "Stability"): the secondary takes over only when its problem is
  // feasible at the current state; otherwise the stack stays in Parent-Child and tries again.
  std::optional<LevelResult> handover;
  if (handoverPending_) {
    handoverPending_ = false;
    LevelResult r = secondary_->solve(secondaryRequest(k, x, plans_.front()));
    if (r.solved) {
      switches_.push_back(k - 1);  // like every switch: the last step of the phase that ends
      spdlog::info("{}: k={} {} dropped, the secondary takes over", name_, k, levels_[1].spec().name);
      top_ = 0;
      inSecondary_ = true;
      handover = std::move(r);
    } else {
      LevelStats& st = stats_.back();  // the attempt is computation of this step, and a failed solve
      ++st.solves;
      st.solveMs.push_back(r.solveMs);
      st.iterations.push_back(r.iterations);
      st.infeasible += r.infeasible;
      rec.levelMs.back() = r.solveMs;
      ++deferredHandovers_;
      spdlog::info("{}: k={} hand-over deferred: the secondary problem is {} at x_k", name_, k, r.status);
    }
  }
  if (inSecondary_) {
    LevelResult r = handover ? std::move(*handover) : secondary_->solve(secondaryRequest(k, x, secondaryPlan_));
    LevelStats& st = stats_.back();
    ++st.solves;
    st.solveMs.push_back(r.solveMs);
    st.iterations.push_back(r.iterations);
    countResidual(st, r);
    rec.levelMs.back() = r.solveMs;
    if (!r.solved && r.deadlineFallback) {
      ++st.deadlineFallbacks;
      st.deadlineIterates += r.deadlineIterate;
      spdlog::debug("{}: k={} secondary solve cut by its deadline; applying the shifted plan", name_, k);
    } else if (!r.solved) {
      st.infeasible += r.infeasible;
      ++st.fallbacks;
      spdlog::info("{}: k={} secondary solve {}; applying the shifted plan", name_, k, r.status);
    }
    secondaryPlan_ = r.plan;
    rec.phase = "secondary";
    rec.parentZ.assign(levels_.size() - 1, VectorXd::Constant(x.size(), std::numeric_limits<double>::quiet_NaN()));
    rec.z = secondaryPlan_.state(k);
    rec.u = secondary_->ancillaryInput(secondaryPlan_.input(k), x, rec.z);  // actual input from the ancillary law
    rec.totalMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return rec;
  }

  // paper section C-MPC: x_k outside Z^C_N (+) E^C -> the Child invokes the Parent
  if (trigger_ == ResolveTrigger::Paper && top_ > 0 && childReaches_ && !childReaches_(x)) {
    forceAll_ = true;
    ++triggered_;
  }
  // Which levels re-solve: a due level forces every level below it (re-solve order, DESIGN section 3).
  std::vector<bool> due(levels_.size(), false);
  bool below = forceAll_;
  for (int l = top_; l >= 0; --l) {
    const LevelSpec& s = levels_[static_cast<size_t>(l)].spec();
    const bool mine = l == 0 || lastSolve_[static_cast<size_t>(l)] < 0 || k - lastSolve_[static_cast<size_t>(l)] >= s.updateEvery;
    below = below || mine;
    due[static_cast<size_t>(l)] = below;
  }
  forceAll_ = false;
  for (int l = top_; l >= 0; --l) {
    if (!due[static_cast<size_t>(l)]) continue;
    Level& L = levels_[static_cast<size_t>(l)];
    Plan& mine = plans_[static_cast<size_t>(l)];
    LevelRequest req;
    req.k = k;
    if (l == 0) {
      req.anchor = x;
    } else {
      const Plan& lower = plans_[static_cast<size_t>(l - 1)];
      req.anchor = lower.covers(k, 0) ? lower.state(k) : x;  // the level below's latest prediction
    }
    req.warmStartState = mine.covers(k, 0) ? mine.state(k) : req.anchor;
    if (l < top_) {
      req.parent = &plans_[static_cast<size_t>(l + 1)];
      req.parentSpec = &levels_[static_cast<size_t>(l + 1)].spec();
    }
    req.previous = &mine;
    LevelResult r = L.solve(req);
    LevelStats& st = stats_[static_cast<size_t>(l)];
    ++st.solves;
    st.solveMs.push_back(r.solveMs);
    st.iterations.push_back(r.iterations);
    countResidual(st, r);
    rec.levelMs[static_cast<size_t>(l)] = r.solveMs;
    if (req.parent) st.maxWarmStartViolation = std::max(st.maxWarmStartViolation, r.warmStartViolation);
    lastSolve_[static_cast<size_t>(l)] = k;
    if (r.solved) {
      mine = r.plan;
      continue;
    }
    const int belowHorizon = l > 0 ? levels_[static_cast<size_t>(l - 1)].spec().horizon : 0;
    const bool keep = l == top_ && l > 0 && mine.covers(k, belowHorizon);
    if (r.deadlineFallback) {
      ++st.deadlineFallbacks;
      st.deadlineIterates += r.deadlineIterate && !keep;  // counted when applied
    } else {
      st.infeasible += r.infeasible;
      ++st.fallbacks;
    }
    const auto lvl = r.deadlineFallback ? spdlog::level::debug : spdlog::level::info;  // deadline cuts are routine
    if (keep) {
      spdlog::log(lvl, "{}: k={} {} solve {}; keeping its previous plan", name_, k, L.spec().name, r.status);
    } else {
      spdlog::log(lvl, "{}: k={} {} solve {}; applying the warm start (Theorem 2)", name_, k, L.spec().name, r.status);
      mine = r.plan;
    }
    if (l == 0 && top_ > 0 && trigger_ == ResolveTrigger::TubeExit && !r.deadlineFallback) {
      forceAll_ = true;  // the Child invokes the Parent
      ++triggered_;
    }
  }
  // Theorem 1 / paper eq. (state2): every step j of each new plan of a level (solution or fallback)
  // lies in its parent's tube z^l_j (+) E_l.
  for (int l = 1; l <= top_; ++l) {
    if (!due[static_cast<size_t>(l - 1)]) continue;  // the plan below was checked when it was made
    const Plan& lower = plans_[static_cast<size_t>(l - 1)];
    const Plan& upper = plans_[static_cast<size_t>(l)];
    if (!lower.covers(k, 0) || !upper.covers(k, 0)) continue;
    const auto [worst, out] = planOutsideTube(lower, upper, levels_[static_cast<size_t>(l)].spec().tube.polytope, k);
    rec.tubeViolation[static_cast<size_t>(l)] = worst;
    if (!out) continue;
    LevelStats& st = stats_[static_cast<size_t>(l)];
    ++st.tubeViolations;
    st.maxTubeViolation = std::max(st.maxTubeViolation, worst);
    spdlog::debug("{}: k={} the plan of level {} leaves the tube of level {} by {:.3g}", name_, k, l - 1, l, worst);
  }
  for (size_t l = 1; l < levels_.size(); ++l) {
    const Plan& pl = plans_[l];
    rec.parentZ.push_back(static_cast<int>(l) <= top_ && pl.covers(k, 0)
                              ? VectorXd(pl.state(k))
                              : VectorXd::Constant(x.size(), std::numeric_limits<double>::quiet_NaN()));
  }
  const Plan& cp = plans_.front();
  rec.phase = top_ > 0 ? "P" + std::to_string(top_) : (levels_.size() == 1 ? "tmpc" : "child");
  rec.z = cp.state(k);
  rec.u = levels_.front().ancillaryInput(cp.input(k), x, rec.z);  // u_k = v^C_k + K_0 (x_k - z^C_k) (+ compensation)

  // Phases: the top is dropped once the level below's nominal enters r_top (+) E_top.
  if (top_ > 0) {
    const LevelSpec& ts = levels_[static_cast<size_t>(top_)].spec();
    const VectorXd zb = plans_[static_cast<size_t>(top_ - 1)].state(k);
    if (ts.tube.polytope.contains(VectorXd(zb - ts.target), 1e-9)) {
      if (top_ == 1 && secondary_) {
        handoverPending_ = true;  // decided at the next step, on the secondary's feasibility there
      } else {
        spdlog::info("{}: k={} {} dropped (level below entered its tube at the target)", name_, k, ts.name);
        switches_.push_back(k);
        --top_;
        forceAll_ = true;
      }
    }
  }
  rec.totalMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return rec;
}

}  // namespace pcmpc::hierarchy
