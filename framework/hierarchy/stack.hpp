#pragma once
// The layer stack: Parent levels over one Child, with phases and a secondary controller.
// A conventional tube MPC is a stack with one level (the top) and no secondary.
#include <Eigen/Core>
#include <algorithm>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hierarchy/controller.hpp"
#include "hierarchy/level.hpp"

namespace pcmpc::hierarchy {

/// Tolerance of every counted tube exit: a point p counts as outside the tube {c} (+) E when
/// E.distance(p - c) > absolute + relative * max(|p|_inf, |c|_inf) (round-off of p - c scales with
/// the larger of the two); for a plan inside its parent's tube (Theorem 1) the norms are the largest
/// over the plan, since a solved plan's round-off scales with its largest state. Condensed QPs over
/// 100+ steps on states of ~1e4 leave ~5e-5 on active corridor rows, hence the relative part.
struct TubeTolerance {
  double absolute = 1e-7, relative = 1e-8;
  double at(const Eigen::VectorXd& p, const Eigen::VectorXd& c) const {
    return absolute + relative * std::max(p.lpNorm<Eigen::Infinity>(), c.lpNorm<Eigen::Infinity>());
  }
};
inline constexpr TubeTolerance kTubeTolerance{};

/// Theorem 1 / paper eq. (state2), as every new plan of a level is counted against its parent's:
/// the largest distance of `lower`'s states at every time from k to the end of the shorter plan
/// beyond the tube z^up_t (+) E around `upper`'s states, and whether any exceeds kTubeTolerance (its
/// norms taken over the plans). `diff` is scratch (size n).
std::pair<double, bool> planOutsideTube(const Plan& lower, const Plan& upper, const sets::Polytope& E, long k, Eigen::VectorXd& diff);

/// When the Parents are re-solved besides their update period.
enum class ResolveTrigger {
  TubeExit,  ///< x_k left the Child tube, or the Child's solve failed (pcmpc's default)
  Paper,     ///< paper section C-MPC: x_k outside Z^C_N (+) E^C, the Child's own reach
};

class StackController final : public Controller {
 public:
  /// levels[0] is the Child, levels.back() the top Parent.
  StackController(std::string name, std::vector<LevelSpec> levels, std::optional<LevelSpec> secondary);
  /// The paper's trigger: `childReaches(x)` says whether x lies in Z^C_N (+) E^C (the Child alone
  /// can steer it into its terminal region); checked at every step while a Parent is active.
  void setPaperTrigger(std::function<bool(const Eigen::VectorXd&)> childReaches) {
    trigger_ = ResolveTrigger::Paper;
    childReaches_ = std::move(childReaches);
  }
  ResolveTrigger resolveTrigger() const { return trigger_; }
  const std::string& name() const override { return name_; }
  /// An independent controller for another thread (Monte Carlo workers): it shares the read-only
  /// design (sets, tubes, models) and owns fresh solvers and workspaces; it starts reset.
  StackController replica() const;
  void reset() override;
  StepRecord step(long k, const Eigen::VectorXd& x);
  /// The same into `rec`, whose buffers are reused: with linear levels on a condensed solver that
  /// implements QpSolver::solveInto, a step allocates nothing once the sizes have been seen
  /// (tests/test_allocations.cpp).
  void step(long k, const Eigen::VectorXd& x, StepRecord& rec) override;

  const std::vector<LevelStats>& stats() const override { return stats_; }
  const std::vector<long>& phaseSwitchSteps() const override { return switches_; }
  int triggeredResolves() const override { return triggered_; }
  int deferredHandovers() const override { return deferredHandovers_; }
  bool nominalInTerminal(const Eigen::VectorXd& z) const override;
  bool converged(const Eigen::VectorXd& x, const sets::Polytope& W) const override;
  std::string phaseNote() const override;
  std::vector<TubeGuarantee> tubeGuarantees() const override;
  int numLevels() const { return static_cast<int>(levels_.size()); }
  const Level& level(int l) const { return levels_[static_cast<size_t>(l)]; }
  const Level* secondary() const { return secondary_ ? &*secondary_ : nullptr; }
  /// Plans of the levels after the last step (index 0 = Child).
  const std::vector<Plan>& plans() const { return plans_; }

 private:
  std::string name_;
  std::vector<Level> levels_;
  std::optional<Level> secondary_;
  std::vector<Plan> plans_;
  std::vector<LevelRequest> requests_;  ///< per level, reused by every step
  std::vector<LevelResult> results_;
  std::vector<char> due_;
  Eigen::VectorXd scratchZ_, scratchE_;
  Plan secondaryPlan_;
  std::vector<long> lastSolve_;
  std::vector<LevelStats> stats_;
  std::vector<long> switches_;
  int top_ = 0;
  const LevelRequest& secondaryRequest(long k, const Eigen::VectorXd& x, const Plan& previous);
  LevelRequest secondaryRequest_;
  LevelResult secondaryResult_;
  ResolveTrigger trigger_ = ResolveTrigger::TubeExit;
  std::function<bool(const Eigen::VectorXd&)> childReaches_;
  bool inSecondary_ = false, handoverPending_ = false;
  /// Every active level re-solves at step resolveAt_ (-1: none forced): set by forceResolve, read
  /// when the step's due levels are decided.
  long resolveAt_ = -1;
  /// Forces a re-solve of every active level at step `at` (the step being computed when its due
  /// levels are still to be decided, else k + 1); `triggered` counts it in triggeredResolves().
  void forceResolve(long at, bool triggered);
  // Asynchronous Parent (DESIGN section 8): the worker thread and its one plan in flight. A copy of
  // the controller gets its own (idle) worker.
  struct AsyncWorker;
  struct AsyncHandle {
    std::unique_ptr<AsyncWorker> worker;
    AsyncHandle();
    ~AsyncHandle();
    AsyncHandle(const AsyncHandle&);
    AsyncHandle& operator=(const AsyncHandle&);
    AsyncHandle(AsyncHandle&&) noexcept;
    AsyncHandle& operator=(AsyncHandle&&) noexcept;
  };
  AsyncHandle async_;
  bool asyncMode() const { return levels_.size() == 2 && levels_[1].spec().asyncDelay > 0; }
  void dropAsync();  ///< waits for a plan in flight and drops it
  void giveUpAsync();  ///< the plan in flight, if any, is dropped when it arrives (no wait); counted as dropped
  double adoptAsync(long k);  ///< the plan due at k, if any; returns the wait in ms
  void launchAsync(long k);
  int triggered_ = 0, deferredHandovers_ = 0;
  long lastK_ = -1;  ///< the last step (phaseNote)
  void prepareLevels();  ///< set-up of every level's roles (Level::prepare)
  /// After an infeasible solve of `L` for `req`: the smallest inflation of its tube rows (LevelRequest::
  /// tubeInflation) that the solver finds feasible, to about 1 % of it, into `r` (r.solved, r.inflation);
  /// `r` unchanged but for its time when none up to the cap is (100 for a corridor, 1 for a top
  /// level's initial tube). `req` is left as it came.
  void solveInflated(Level& L, LevelRequest& req, LevelResult& r);
  LevelResult inflateTrial_, inflateBest_;
};

}  // namespace pcmpc::hierarchy
