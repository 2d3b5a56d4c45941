#include "hierarchy/stack.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

#include "util/error.hpp"

namespace pcmpc::hierarchy {

using Eigen::VectorXd;

std::pair<double, bool> planOutsideTube(const Plan& lower, const Plan& upper, const sets::Polytope& E, long k, VectorXd& diff) {
  // round-off of a solved plan scales with the plan's largest state, not with each state's own
  const long last = std::min(lower.lastState(), upper.lastState());
  if (last < k) return {0.0, false};
  const long n = static_cast<long>(last - k + 1);
  const double scale = std::max(lower.z.middleCols(k - lower.k0, n).lpNorm<Eigen::Infinity>(),
                                upper.z.middleCols(k - upper.k0, n).lpNorm<Eigen::Infinity>());
  const double tol = kTubeTolerance.absolute + kTubeTolerance.relative * scale;  // kTubeTolerance.at over the plan
  double worst = 0.0;
  bool out = false;
  for (long t = k; t <= last; ++t) {
    diff = lower.z.col(t - lower.k0) - upper.z.col(t - upper.k0);
    const double d = E.distance(diff);
    worst = std::max(worst, d);
    out = out || d > tol;
  }
  return {worst, out};
}

namespace {
// The status of a solve for a log line at `lvl`, built only when the line is logged (a step that
// logs nothing allocates nothing).
std::string statusFor(spdlog::level::level_enum lvl, const LevelResult& r) {
  return spdlog::should_log(lvl) ? r.describe() : std::string();
}

void countResidual(LevelStats& st, const LevelResult& r) {
  st.maxResidual = std::max(st.maxResidual, r.residual);
  if (r.solved && r.residual > kResidualTolerance * (1.0 + r.plan.z.lpNorm<Eigen::Infinity>())) ++st.inaccurateSolves;
}

// One solve of a level, counted the same way wherever it ran (a level of the stack, the secondary,
// the asynchronous Parent's worker): its time, iterations and residual.
void countSolve(LevelStats& st, const LevelResult& r) {
  ++st.solves;
  st.solveMs.push_back(r.solveMs);
  st.iterations.push_back(r.iterations);
  countResidual(st, r);
}

// A solve that did not succeed: a deadline cut (its last iterate counted when it is what is applied)
// or a fallback (and an infeasible one).
void countFailure(LevelStats& st, const LevelResult& r, bool iterateApplied) {
  if (r.deadlineFallback) {
    ++st.deadlineFallbacks;
    st.deadlineIterates += r.deadlineIterate && iterateApplied;
  } else {
    st.infeasible += r.infeasible;
    ++st.fallbacks;
  }
}
}  // namespace

// The asynchronous Parent's worker: one thread, started on the first launch, solving one request at
// a time on its own replica of the Parent's Level (so a synchronous solve of the Parent, forced on
// the main thread, never waits for a plan in flight: that plan is dropped when it arrives).
struct StackController::AsyncWorker {
  std::unique_ptr<Level> own;  ///< the Parent's level, replicated (its own solvers and workspaces)
  std::mutex mu;
  std::condition_variable cv;
  std::thread thread;
  bool stop = false, pending = false, done = false;
  Level* level = nullptr;
  LevelRequest req;
  Plan previous;
  LevelResult result;
  std::exception_ptr error;
  // main thread only
  bool inFlight = false;
  long adoptAt = -1;  ///< -1: the plan in flight was given up (late, superseded), dropped when it arrives
  Eigen::VectorXd anchor;  ///< the Child's prediction z^C_{adoptAt} the plan was made for (its row initi2)

  void run() {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      cv.wait(lock, [this] { return stop || pending; });
      if (stop) return;
      pending = false;
      lock.unlock();
      LevelResult r;
      std::exception_ptr e;
      try {
        r = level->solve(req);
      } catch (...) {
        e = std::current_exception();
      }
      lock.lock();
      result = std::move(r);
      error = e;
      done = true;
      cv.notify_all();
    }
  }
  void launch(Level& l, long adopt) {
    if (!thread.joinable()) thread = std::thread([this] { run(); });
    {
      std::lock_guard<std::mutex> lock(mu);
      level = &l;
      req.previous = &previous;
      done = false;
      pending = true;
    }
    cv.notify_all();
    inFlight = true;
    adoptAt = adopt;
  }
  bool ready() {
    std::lock_guard<std::mutex> lock(mu);
    return done;
  }
  LevelResult take() {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [this] { return done; });
    done = false;
    inFlight = false;
    adoptAt = -1;
    if (error) std::rethrow_exception(std::exchange(error, nullptr));
    return std::move(result);
  }
  ~AsyncWorker() {
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    cv.notify_all();
    if (thread.joinable()) thread.join();
  }
};

StackController::AsyncHandle::AsyncHandle() : worker(std::make_unique<AsyncWorker>()) {}
StackController::AsyncHandle::~AsyncHandle() = default;
StackController::AsyncHandle::AsyncHandle(const AsyncHandle&) : worker(std::make_unique<AsyncWorker>()) {}
StackController::AsyncHandle& StackController::AsyncHandle::operator=(const AsyncHandle&) {
  worker = std::make_unique<AsyncWorker>();
  return *this;
}
StackController::AsyncHandle::AsyncHandle(AsyncHandle&&) noexcept = default;
StackController::AsyncHandle& StackController::AsyncHandle::operator=(AsyncHandle&&) noexcept = default;

void StackController::giveUpAsync() {
  AsyncWorker& w = *async_.worker;
  if (!w.inFlight || w.adoptAt < 0) return;
  w.adoptAt = -1;  // dropped when it arrives (the worker's own level: nothing here waits for it)
  ++stats_[1].asyncDropped;
}

void StackController::dropAsync() {
  AsyncWorker& w = *async_.worker;
  if (!w.inFlight) return;
  try {
    (void)w.take();
  } catch (const std::exception& e) {  // the plan is not used: its failure only logged
    spdlog::debug("{}: a dropped asynchronous plan had failed: {}", name_, e.what());
  }
}

double StackController::adoptAsync(long k) {
  AsyncWorker& w = *async_.worker;
  if (!w.inFlight) return 0.0;
  const LevelSpec& ps = levels_[1].spec();
  LevelStats& st = stats_[1];
  if (w.adoptAt < 0) {  // given up earlier: dropped once it arrives
    if (w.ready()) dropAsync();
    return 0.0;
  }
  if (w.adoptAt != k) return 0.0;
  if (resolveAt_ >= 0 && resolveAt_ <= k) {  // a synchronous re-solve is forced at this step: it replaces the plan
    giveUpAsync();
    return 0.0;
  }
  if (!ps.asyncWait && !w.ready()) {  // a real-time loop: not ready at its step, the old plan stays
    ++st.asyncLate;
    w.adoptAt = -1;
    spdlog::debug("{}: k={} the asynchronous {} plan is not ready; keeping the old plan", name_, k, ps.name);
    return 0.0;
  }
  const auto tw = std::chrono::steady_clock::now();
  LevelResult r = w.take();
  const double waited = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tw).count();
  st.asyncMaxWaitMs = std::max(st.asyncMaxWaitMs, waited);
  countSolve(st, r);
  const bool late = ps.asyncBudgetMs > 0 && r.solveMs > ps.asyncBudgetMs;
  if (r.solved && !late) {
    // Theorem 2's premise under the new plan, checked: the Child's latest prediction for k lies in
    // z^{P,new}_k (+) E^P. The plan was made for the Child's prediction at launch, z^C_{k|k-d-1};
    // the Child's plans made since may have moved it (docs/composing-hierarchies.md, "An
    // asynchronous Parent"). If it does not, the old plan, whose corridor the Child's plan keeps,
    // stays.
    const Plan& child = plans_[0];
    double out = 0.0, tol = 0.0;
    if (child.covers(k, 0)) {
      scratchZ_ = child.state(k);
      scratchE_ = scratchZ_ - r.plan.state(k);
      out = ps.tube.polytope.distance(scratchE_);
      tol = kTubeTolerance.absolute + kTubeTolerance.relative * std::max(scratchZ_.lpNorm<Eigen::Infinity>(),
                                                                        r.plan.z.col(0).lpNorm<Eigen::Infinity>());
    }
    if (child.covers(k, 0) && out > tol) {
      ++st.asyncRejected;
      spdlog::debug("{}: k={} the asynchronous {} plan leaves the Child's prediction outside its tube (by {:.3g}); keeping the old plan",
                    name_, k, ps.name, out);
      return waited;
    }
    plans_[1] = std::move(r.plan);  // starts at k, anchored to the Child's prediction (launchAsync)
    lastSolve_[1] = k;
    ++st.asyncAdopted;
  } else if (late) {
    ++st.asyncLate;
    spdlog::debug("{}: k={} the asynchronous {} plan took {:.3f} ms (budget {:.3f}); keeping the old plan", name_, k,
                  ps.name, r.solveMs, ps.asyncBudgetMs);
  } else {
    if (r.deadlineFallback) {
      ++st.deadlineFallbacks;
    } else {
      st.infeasible += r.infeasible;
      ++st.fallbacks;
    }
    ++st.asyncLate;
    spdlog::info("{}: k={} asynchronous {} solve {}; keeping the old plan", name_, k, ps.name, statusFor(spdlog::level::info, r));
  }
  return waited;
}

namespace {
constexpr double kMaxCorridorInflation = 100.0;   // under a parent: z_j in z^P_j (+) (1 + a) E_P
constexpr double kMaxInitialTubeInflation = 1.0;  // a top level: x in z_0 (+) (1 + a) E
}  // namespace

void StackController::solveInflated(Level& L, LevelRequest& req, LevelResult& r) {
  // paper Theorem 2: a level's problem is feasible when its premise holds; when it fails (a model
  // error outside W^P, x outside the feasible region), the plan of the smallest tube inflation that
  // the solver finds feasible leaves the tube by the least (bracketed by factors of 4 from 0.01 up
  // to 100, then bisected to 1 % of the bracket); otherwise the warm start follows
  // A top level's initial tube is inflated at most to twice its size: a plan whose z_0 lies further
  // from x asks the ancillary law for inputs the tube was not made for (a start far outside the
  // feasible region), where the warm start (z_0 = x, the terminal law) is the better fallback.
  const double cap = req.parent ? kMaxCorridorInflation : kMaxInitialTubeInflation;
  struct Restore {  // req is the level's reused request: never left inflated, also when a solve throws
    LevelRequest& q;
    ~Restore() { q.tubeInflation = 0.0; }
  } restore{req};
  double ms = r.solveMs, lo = 0.0, hi = 0.0;
  bool found = false;
  for (double a = std::min(0.01, cap), last = 0.0; a > last && !found; last = a, a = std::min(cap, 4.0 * a)) {
    req.tubeInflation = a;
    L.solve(req, inflateTrial_);
    ms += inflateTrial_.solveMs;
    if (inflateTrial_.solved) {
      found = true;
      hi = a;
      std::swap(inflateBest_, inflateTrial_);
    } else if (!inflateTrial_.infeasible) {
      break;  // the solver failed otherwise: no inflation is known to help
    } else {
      lo = a;
    }
  }
  // to 1 % of the inflation, and no finer than 1e-6 (a start on the region's boundary needs ~1e-7)
  for (int it = 0; found && hi - lo > 0.01 * hi && hi > 1e-6 && it < 40; ++it) {
    req.tubeInflation = 0.5 * (lo + hi);
    L.solve(req, inflateTrial_);
    ms += inflateTrial_.solveMs;
    if (inflateTrial_.solved) {
      hi = req.tubeInflation;
      std::swap(inflateBest_, inflateTrial_);
    } else {
      lo = req.tubeInflation;
    }
  }
  req.tubeInflation = 0.0;
  if (found) {
    // the warm start and its violation stay those of the paper's problem
    std::swap(inflateBest_.warmStart, r.warmStart);
    inflateBest_.warmStartViolation = r.warmStartViolation;
    std::swap(r, inflateBest_);
    r.infeasible = false;
  }
  r.solveMs = ms;
}

void StackController::launchAsync(long k) {
  AsyncWorker& w = *async_.worker;
  const LevelSpec& ps = levels_[1].spec();
  const long d = ps.asyncDelay;
  const Plan& old = plans_[1];
  // a plan given up earlier (a forced re-solve, a late plan): with wait on, it is awaited and
  // dropped now, so that the next launch does not depend on the worker's timing (deterministic runs)
  if (w.inFlight && w.adoptAt < 0 && ps.asyncWait) dropAsync();
  if (w.inFlight || lastSolve_[1] < 0 || k + d - lastSolve_[1] < ps.updateEvery || !old.covers(k + d, 0)) return;
  // The plan for k + d is the synchronous Parent's problem at k + d (paper eq. Parent, initi2),
  // anchored to the Child's prediction for k + d made at this step, z^C_{k+d|k} (it carries the
  // measurement x_k): feasible, since the Child's plan keeps that prediction in the current
  // corridor z^{P,old}_{k+d} (+) E^P, so the old plan's tail is a point of the problem. Its warm
  // start is that tail. At k + d the premise of Theorem 2 under the new plan is checked (adoptAsync).
  const Plan& child = plans_[0];
  if (child.covers(k + d, 0) && child.k0 >= lastSolve_[1])
    w.anchor = child.state(k + d);
  else
    w.anchor = old.state(k + d);  // (a Child horizon shorter than d: the Parent's own prediction)
  w.previous = old;
  w.req.k = k + d;
  w.req.anchor = w.anchor;
  w.req.warmStartState = old.state(k + d);
  w.req.fixInitialState = false;
  w.req.parent = nullptr;
  w.req.parentSpec = nullptr;
  w.launch(*w.own, k + d);
}

StackController::StackController(std::string name, std::vector<LevelSpec> levels, std::optional<LevelSpec> secondary)
    : name_(std::move(name)) {
  if (levels.empty()) throw Error(name_ + ": a controller needs at least one level");
  for (auto& l : levels) levels_.emplace_back(std::move(l));
  if (secondary) secondary_.emplace(std::move(*secondary));
  for (size_t l = 0; l < levels_.size(); ++l) {
    const LevelSpec& s = levels_[l].spec();
    if (s.asyncDelay <= 0) continue;
    if (levels_.size() != 2 || l != 1)
      throw Error(s.name + ": an asynchronous Parent must be the top Parent of a bi-level stack (deeper stacks: DESIGN section 8)");
    if (s.asyncDelay > s.updateEvery)
      throw Error(s.name + ": the asynchronous delay " + std::to_string(s.asyncDelay) + " exceeds update_every " + std::to_string(s.updateEvery));
    if (!s.linear) throw Error(s.name + ": an asynchronous Parent needs a linear level");
  }
  prepareLevels();
  reset();
}

void StackController::prepareLevels() {
  // set up once: every role each level can take (top once the levels above are dropped; the
  // asynchronous Parent's fixed initial state; under its parent last, the role it starts in, so
  // that its Hessians are the newest in a solver's cache of factorisations)
  for (size_t l = 0; l < levels_.size(); ++l) {
    levels_[l].prepare(nullptr);
    if (levels_[l].spec().asyncDelay > 0) {  // the worker's own replica, as the top level
      async_.worker->own = std::make_unique<Level>(levels_[l].replica());
      async_.worker->own->prepare(nullptr);
    }
    if (l + 1 < levels_.size()) levels_[l].prepare(&levels_[l + 1].spec());
  }
  if (secondary_) secondary_->prepare(nullptr);
}

StackController StackController::replica() const {
  StackController copy(*this);
  for (size_t l = 0; l < levels_.size(); ++l) copy.levels_[l] = levels_[l].replica();
  if (secondary_) copy.secondary_.emplace(secondary_->replica());
  copy.prepareLevels();  // the replicas' own solvers factorise now too (the set-ups are shared: found, not rebuilt)
  copy.reset();
  return copy;
}

void StackController::reset() {
  dropAsync();
  if (async_.worker->own) async_.worker->own->reset();
  for (auto& l : levels_) l.reset();
  if (secondary_) secondary_->reset();
  plans_.assign(levels_.size(), Plan{});
  secondaryPlan_ = Plan{};
  lastSolve_.assign(levels_.size(), -1);
  stats_.assign(levels_.size() + (secondary_ ? 1 : 0), LevelStats{});
  for (auto& st : stats_) {  // per-solve statistics: amortised, no allocation for the first 4096 solves
    st.solveMs.reserve(4096);
    st.iterations.reserve(4096);
  }
  requests_.assign(levels_.size(), LevelRequest{});
  results_.assign(levels_.size(), LevelResult{});
  switches_.reserve(16);
  for (size_t l = 0; l < levels_.size(); ++l) stats_[l].name = levels_[l].spec().name;
  if (secondary_) stats_.back().name = secondary_->spec().name;
  switches_.clear();
  top_ = static_cast<int>(levels_.size()) - 1;
  inSecondary_ = false;
  handoverPending_ = false;
  deferredHandovers_ = 0;
  lastK_ = -1;
  resolveAt_ = -1;
  triggered_ = 0;
}

bool StackController::nominalInTerminal(const VectorXd& z) const {
  const LevelSpec& s = secondary_ ? secondary_->spec() : levels_.front().spec();
  return s.terminal && s.terminal->contains(z, 1e-6);
}

std::vector<TubeGuarantee> StackController::tubeGuarantees() const {
  std::vector<TubeGuarantee> out;
  auto add = [&](const LevelSpec& sp) { out.push_back({sp.name, sp.tube.guarantee}); };
  for (const auto& l : levels_) add(l.spec());
  if (secondary_) add(secondary_->spec());
  return out;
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


const LevelRequest& StackController::secondaryRequest(long k, const VectorXd& x, const Plan& previous) {
  LevelRequest& req = secondaryRequest_;  // kept: its vectors are reused
  req.k = k;
  req.anchor = x;
  req.previous = &previous;
  req.parent = nullptr;
  req.parentSpec = nullptr;
  req.fixInitialState = false;
  if (previous.covers(k, 0))
    req.warmStartState = previous.state(k);
  else
    req.warmStartState.resize(0);
  return req;
}

StepRecord StackController::step(long k, const VectorXd& x) {
  StepRecord rec;
  step(k, x, rec);
  return rec;
}

void StackController::step(long k, const VectorXd& x, StepRecord& rec) {
  const auto t0 = std::chrono::steady_clock::now();
  rec.k = k;
  rec.totalMs = rec.asyncWaitMs = rec.stageCost = rec.stateViolation = rec.inputViolation = 0.0;
  rec.levelMs.assign(stats_.size(), 0.0);
  rec.tubeViolation.assign(levels_.size(), 0.0);
  const LevelSpec& child = levels_.front().spec();

  // Tube check of the Child (or secondary): x_k in z_{k|k-1} (+) E_0 (paper Theorem 2's premise).
  const Plan& lowPlan = inSecondary_ ? secondaryPlan_ : plans_.front();
  const size_t lowIdx = inSecondary_ ? stats_.size() - 1 : 0;
  if (lowPlan.valid() && lowPlan.covers(k, 0)) {
    VectorXd& zc = scratchZ_;
    VectorXd& e = scratchE_;
    zc = lowPlan.state(k);
    e = x - zc;
    const double d = child.tube.polytope.distance(e);
    rec.tubeViolation.front() = std::max(0.0, d);
    if (d > kTubeTolerance.at(x, zc)) {
      LevelStats& st = stats_[lowIdx];
      ++st.tubeViolations;
      st.maxTubeViolation = std::max(st.maxTubeViolation, d);
      spdlog::debug("{}: k={} the state left the Child tube by {:.3g}", name_, k, d);
      if (!inSecondary_ && top_ > 0 && trigger_ == ResolveTrigger::TubeExit)
        forceResolve(k, true);  // the Child invokes the Parent: the levels re-solve now, at k
    }
  }

  // Hand-over (paper section "Stability"): the secondary takes over only when its problem is
  // feasible at the current state; otherwise the stack stays in Parent-Child and tries again.
  bool handover = false;  // the secondary's solve of this step is in secondaryResult_
  if (handoverPending_) {
    handoverPending_ = false;
    LevelResult& r = secondaryResult_;
    secondary_->solve(secondaryRequest(k, x, plans_.front()), r);
    if (r.solved) {
      switches_.push_back(k - 1);  // like every switch: the last step of the phase that ends
      spdlog::info("{}: k={} {} dropped, the secondary takes over (switch recorded at {}, the last step of the phase that ends)",
                   name_, k, levels_[1].spec().name, k - 1);
      top_ = 0;
      inSecondary_ = true;
      handover = true;
    } else {
      LevelStats& st = stats_.back();  // the attempt is computation of this step, and a failed solve
      countSolve(st, r);
      st.infeasible += r.infeasible;
      rec.levelMs.back() = r.solveMs;
      ++deferredHandovers_;
      spdlog::info("{}: k={} hand-over deferred: the secondary problem is {} at x_k", name_, k, statusFor(spdlog::level::info, r));
    }
  }
  if (asyncMode() && (top_ != 1 || inSecondary_) && async_.worker->inFlight && async_.worker->adoptAt >= 0) {
    async_.worker->adoptAt = -1;  // the Parent was dropped: its plan in flight is dropped when it arrives
    ++stats_[1].asyncDropped;
  }
  if (asyncMode() && async_.worker->inFlight && async_.worker->adoptAt < 0 && async_.worker->ready()) dropAsync();
  // paper section C-MPC: x_k outside Z^C_N (+) E^C -> the Child invokes the Parent
  if (trigger_ == ResolveTrigger::Paper && top_ > 0 && childReaches_ && !childReaches_(x))
    forceResolve(k, true);  // now, at k
  // Asynchronous Parent: the plan due at k is adopted (the adoption step's wait is no step latency).
  const bool async = asyncMode() && top_ == 1;
  rec.asyncWaitMs = async ? adoptAsync(k) : 0.0;
  // Which levels re-solve: a due level forces every level below it (re-solve order, DESIGN section 3).
  std::vector<char>& due = due_;
  due.assign(levels_.size(), 0);
  bool below = resolveAt_ >= 0 && resolveAt_ <= k;
  for (int l = top_; l >= 0; --l) {
    const LevelSpec& s = levels_[static_cast<size_t>(l)].spec();
    const bool periodic = lastSolve_[static_cast<size_t>(l)] < 0 || k - lastSolve_[static_cast<size_t>(l)] >= s.updateEvery;
    // an asynchronous Parent solves here only for its first plan, when forced, or when its plan no
    // longer covers the Child (its late plans); its periodic solves run on the worker
    const bool mine = l == 0 || (async && l == 1 ? lastSolve_[1] < 0 || !plans_[1].covers(k, levels_[0].spec().horizon) : periodic);
    below = below || mine;
    due[static_cast<size_t>(l)] = below;
  }
  resolveAt_ = -1;
  // Level 0 of the loop is the Child, or the secondary once it has taken over (top_ is then 0): the
  // same request, solve, counts and fallback.
  const bool second = inSecondary_;
  auto levelAt = [&](int l) -> Level& { return l == 0 && second ? *secondary_ : levels_[static_cast<size_t>(l)]; };
  auto planAt = [&](int l) -> Plan& { return l == 0 && second ? secondaryPlan_ : plans_[static_cast<size_t>(l)]; };
  const size_t lowStats = second ? stats_.size() - 1 : 0;
  for (int l = top_; l >= 0; --l) {
    if (!due[static_cast<size_t>(l)]) continue;
    if (async && l == 1) {  // a synchronous solve of the asynchronous Parent: its plan in flight is given up, not awaited
      giveUpAsync();
      ++stats_[1].asyncSynchronous;
    }
    Level& L = levelAt(l);
    Plan& mine = planAt(l);
    LevelRequest& req = l == 0 && second ? secondaryRequest_ : requests_[static_cast<size_t>(l)];  // kept: its vectors are reused
    req.k = k;
    req.fixInitialState = false;
    if (l == 0) {
      req.anchor = x;
    } else {
      const Plan& lower = plans_[static_cast<size_t>(l - 1)];
      if (lower.covers(k, 0))
        req.anchor = lower.state(k);  // the level below's latest prediction
      else
        req.anchor = x;
    }
    if (mine.covers(k, 0))
      req.warmStartState = mine.state(k);
    else
      req.warmStartState = req.anchor;
    req.parent = nullptr;
    req.parentSpec = nullptr;
    if (l < top_) {
      req.parent = &plans_[static_cast<size_t>(l + 1)];
      req.parentSpec = &levels_[static_cast<size_t>(l + 1)].spec();
    }
    req.previous = &mine;
    LevelResult& r = l == 0 && second ? secondaryResult_ : results_[static_cast<size_t>(l)];
    if (!(l == 0 && handover)) L.solve(req, r);  // the hand-over step solved the secondary above
    const size_t si = l == 0 ? lowStats : static_cast<size_t>(l);
    LevelStats& st = stats_[si];
    if (!r.solved && r.infeasible && !r.deadlineFallback && L.spec().inflateOnInfeasible && !(l == 0 && handover)) {
      solveInflated(L, req, r);
      if (r.solved) {
        ++st.inflatedSolves;
        ++st.infeasible;  // the paper's problem was infeasible
        st.maxInflation = std::max(st.maxInflation, r.inflation);
        const auto loud = st.inflatedSolves == 1 ? spdlog::level::warn : spdlog::level::info;
        spdlog::log(loud, "{}: k={} {} problem infeasible; applying the plan of its smallest feasible inflation of the {} by {:.4g} "
                    "(the plan may leave the paper's tube by that factor: the guarantees of paper Theorems 1-2 do not hold at this step)",
                    name_, k, L.spec().name, req.parent ? "corridor z^P (+) E_P" : "initial tube x in z_0 (+) E", r.inflation);
      }
    }
    countSolve(st, r);
    rec.levelMs[si] = r.solveMs;
    if (req.parent) st.maxWarmStartViolation = std::max(st.maxWarmStartViolation, r.warmStartViolation);
    lastSolve_[static_cast<size_t>(l)] = k;
    if (r.solved) {
      mine = r.plan;
      // an inflated Child plan may leave the Parent's corridor (Theorem 1): the Child invokes the
      // Parent as after a failed solve, so that its next plan is anchored to this one
      if (l == 0 && r.inflation > 0 && top_ > 0 && trigger_ == ResolveTrigger::TubeExit) forceResolve(k + 1, true);
      continue;
    }
    const int belowHorizon = l > 0 ? levels_[static_cast<size_t>(l - 1)].spec().horizon : 0;
    const bool keep = l == top_ && l > 0 && mine.covers(k, belowHorizon);
    countFailure(st, r, !keep);
    const auto lvl = r.deadlineFallback ? spdlog::level::debug : spdlog::level::info;  // deadline cuts are routine
    if (keep) {
      spdlog::log(lvl, "{}: k={} {} solve {}; keeping its previous plan", name_, k, L.spec().name, statusFor(lvl, r));
    } else {
      // what the fallback is (Level::warmStart): Theorem 2's warm start under a parent, else the
      // shifted previous plan, else (no earlier plan: a top level's first solve) the terminal law
      const char* what = req.parent ? "the warm start (Theorem 2)" : mine.covers(k, 0) ? "the shifted plan" : "the saturated terminal law (no earlier plan)";
      if (r.warmStartViolation > kWarmStartTolerance * (1.0 + r.plan.z.lpNorm<Eigen::Infinity>())) {
        // the applied plan violates the level's own rows: the chain of paper Theorems 1-2 (a
        // feasible plan at every step) is broken here, so no constraint or tube guarantee holds
        // the first such step of a level is a warning; later ones are counted (the summary) and logged
        const auto loud = st.fallbacksWithoutGuarantee++ == 0 ? spdlog::level::warn : spdlog::level::info;
        spdlog::log(loud, "{}: k={} {} solve {}; applying {}, which violates the level's constraints by {:.3g}: the recursive "
                     "feasibility of paper Theorems 1-2 is lost at this step (no constraint or tube guarantee holds from here on)",
                     name_, k, L.spec().name, statusFor(loud, r), what, r.warmStartViolation);
      } else {
        spdlog::log(lvl, "{}: k={} {} solve {}; applying {}", name_, k, L.spec().name, statusFor(lvl, r), what);
      }
      mine = r.plan;
    }
    if (l == 0 && top_ > 0 && trigger_ == ResolveTrigger::TubeExit && !r.deadlineFallback) {
      forceResolve(k + 1, true);  // the Child invokes the Parent: the Parents solved before it, so at k+1
    }
  }
  // after the Child's solve: its plan of this step, made under the Parent's current plan, is the
  // anchor of the worker's plan for k + d
  if (async && top_ == 1 && !inSecondary_) launchAsync(k);
  // Theorem 1 / paper eq. (state2): every step j of each new plan of a level (solution or fallback)
  // lies in its parent's tube z^l_j (+) E_l.
  for (int l = 1; l <= top_; ++l) {
    if (!due[static_cast<size_t>(l - 1)]) continue;  // the plan below was checked when it was made
    const Plan& lower = plans_[static_cast<size_t>(l - 1)];
    const Plan& upper = plans_[static_cast<size_t>(l)];
    if (!lower.covers(k, 0) || !upper.covers(k, 0)) continue;
    const auto [worst, out] = planOutsideTube(lower, upper, levels_[static_cast<size_t>(l)].spec().tube.polytope, k, scratchE_);
    rec.tubeViolation[static_cast<size_t>(l)] = worst;
    if (!out) continue;
    LevelStats& st = stats_[static_cast<size_t>(l)];
    ++st.tubeViolations;
    st.maxTubeViolation = std::max(st.maxTubeViolation, worst);
    spdlog::debug("{}: k={} the plan of level {} leaves the tube of level {} by {:.3g}", name_, k, l - 1, l, worst);
  }
  rec.parentZ.resize(levels_.size() - 1);
  for (size_t l = 1; l < levels_.size(); ++l) {
    const Plan& pl = plans_[l];
    if (static_cast<int>(l) <= top_ && pl.covers(k, 0))
      rec.parentZ[l - 1] = pl.state(k);
    else
      rec.parentZ[l - 1].setConstant(x.size(), std::numeric_limits<double>::quiet_NaN());
  }
  const Plan& cp = planAt(0);
  rec.activeParents = top_;
  rec.phase = second ? Phase::Secondary : top_ > 0 ? Phase::Parents : levels_.size() == 1 ? Phase::Tmpc : Phase::Child;
  rec.z = cp.state(k);
  levelAt(0).ancillaryInput(cp.input(k), x, rec.z, rec.u);  // u_k = v^C_k + K_0 (x_k - z^C_k) (+ compensation)

  // Phases: the top is dropped once the level below's nominal enters r_top (+) E_top.
  if (top_ > 0) {
    const LevelSpec& ts = levels_[static_cast<size_t>(top_)].spec();
    scratchE_ = plans_[static_cast<size_t>(top_ - 1)].state(k) - ts.target;
    if (ts.tube.polytope.contains(scratchE_, 1e-9)) {
      if (top_ == 1 && secondary_) {
        handoverPending_ = true;  // decided at the next step, on the secondary's feasibility there
      } else {
        spdlog::info("{}: k={} {} dropped (level below entered its tube at the target)", name_, k, ts.name);
        switches_.push_back(k);
        --top_;
        forceResolve(k + 1, false);  // the levels below re-solve under the new top at k+1
      }
    }
  }
  lastK_ = k;
  rec.totalMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() - rec.asyncWaitMs;
}

std::string StackController::phaseNote() const {
  if (lastK_ < 0 || top_ <= 0 || levels_.size() < 2) return {};
  const LevelSpec& up = levels_[static_cast<size_t>(top_)].spec();
  const LevelSpec& low = levels_[static_cast<size_t>(top_ - 1)].spec();
  if (handoverPending_)  // the nominal is inside r (+) E; the secondary's problem decides
    return "the run ended with " + up.name + " active: the hand-over to the secondary was due" +
           (deferredHandovers_ > 0 ? " and deferred " + std::to_string(deferredHandovers_) +
                                         " times (the secondary's problem was infeasible at x_k; deferred_handovers)"
                                   : " at the last step");
  const Plan& below = plans_[static_cast<size_t>(top_ - 1)];
  const double now = below.covers(lastK_, 0) ? up.tube.polytope.distance(below.state(lastK_) - up.target)
                                             : std::numeric_limits<double>::quiet_NaN();
  const double own = up.tube.polytope.distance(low.target - up.target);
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.4g", now);
  std::string note = "the run ended with " + up.name + " active" + (top_ == 1 && secondary_ ? " (no hand-over to the secondary)" : "") +
                     ": at k = " + std::to_string(lastK_) + " the nominal of " + low.name + " was " + buf + " outside r (+) E of " + up.name +
                     " (it is dropped once that nominal is inside; paper section \"Stability\")";
  std::snprintf(buf, sizeof buf, "%.4g", own);
  if (own > 1e-9)
    note += "; the target of " + low.name + " lies " + buf + " outside that set, so its nominal settles outside it: move the targets so that r(" +
            low.name + ") - r(" + up.name + ") is inside E(" + up.name + ")";
  else
    note += "; the target of " + low.name + " lies inside it: a longer run may switch";
  return note;
}

void StackController::forceResolve(long at, bool triggered) {
  resolveAt_ = resolveAt_ >= 0 ? std::min(resolveAt_, at) : at;
  triggered_ += triggered;
}

std::string StepRecord::phaseName() const {
  switch (phase) {
    case Phase::Parents:
      return "P" + std::to_string(activeParents);
    case Phase::Child:
      return "child";
    case Phase::Secondary:
      return "secondary";
    case Phase::Tmpc:
      return "tmpc";
  }
  return "?";
}

}  // namespace pcmpc::hierarchy
