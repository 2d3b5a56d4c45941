#pragma once
// The typed summary of one closed-loop run (io/run_json writes it as summary.json; the keys are in
// docs/json-reference.md, "summary.json").
#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hierarchy/controller.hpp"

namespace pcmpc::sim {

/// Order statistics of a sample of times (ms): nearest-rank quantiles.
struct TimeStats {
  double median = 0.0, p95 = 0.0, p99 = 0.0, max = 0.0, mean = 0.0;
  std::size_t count = 0;
};
/// median, p95, p99, max, mean and count of a sample (empty sample: zeros).
TimeStats timeStats(std::vector<double> v);

/// One level's part of a run (a secondary last).
struct LevelSummary {
  std::string name;
  int tubeViolations = 0;          ///< hierarchy::LevelStats::tubeViolations
  double maxTubeViolation = 0.0;
  int inaccurateSolves = 0;
  double maxResidual = 0.0;
  int infeasible = 0, fallbacks = 0, deadlineFallbacks = 0;
  int fallbacksWithoutGuarantee = 0;  ///< hierarchy::LevelStats::fallbacksWithoutGuarantee
  int inflatedSolves = 0;             ///< hierarchy::LevelStats::inflatedSolves
  double maxInflation = 0.0;
  TimeStats solveMs;
  std::optional<double> maxWarmStartViolation;  ///< levels under a parent (Theorem 2's warm start)
};

/// The asynchronous Parent's counts, summed over the levels (hierarchy::LevelStats).
struct AsyncSummary {
  int adopted = 0, late = 0, dropped = 0, synchronous = 0, rejected = 0;
  double maxWaitMs = 0.0;
};

struct RunSummary {
  std::string controller;
  int steps = 0;            ///< steps done
  bool complete = false;    ///< all steps done
  std::string error;        ///< why the run ended early (a fault); empty otherwise
  double totalCost = 0.0;   ///< sum of x'Qx + u'Ru of the actual system
  bool converged = false;   ///< hierarchy::Controller::converged at the final state
  bool nominalInTerminal = false;
  int inputSaturations = 0;
  double maxInputExcess = 0.0;  ///< largest |u - sat(u)|_inf before the actuator's saturation
  Eigen::VectorXd finalState;
  /// Constraint violations (a distance beyond X or U above kViolationTolerance counts).
  int constraintViolationSteps = 0, stateViolationSteps = 0, inputViolationSteps = 0;
  double maxStateViolation = 0.0, maxInputViolation = 0.0;
  double maxConstraintViolation() const { return std::max(maxStateViolation, maxInputViolation); }
  std::vector<LevelSummary> levels;
  int infeasibleSolves = 0, fallbacks = 0, deadlineFallbacks = 0, deadlineIteratesApplied = 0;
  int fallbacksWithoutGuarantee = 0;  ///< summed over the levels
  int inflatedSolves = 0;             ///< summed over the levels
  TimeStats perIteration;  ///< the step's computation (StepRecord::totalMs); the step latency
  AsyncSummary async;
  int triggeredParentResolves = 0, deferredHandovers = 0;
  std::vector<long> phaseSwitchSteps;
  std::string phaseNote;  ///< hierarchy::Controller::phaseNote after the last step (empty: the last phase reached)
  std::vector<hierarchy::TubeGuarantee> tubeGuarantees;
  /// Tube violations summed over the levels.
  int tubeViolations() const {
    int n = 0;
    for (const auto& l : levels) n += l.tubeViolations;
    return n;
  }
};

}  // namespace pcmpc::sim
