#pragma once
// Closed-loop simulation of a controller against a disturbance sequence, and its results.
#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "design/choices.hpp"
#include "hierarchy/controller.hpp"
#include "sim/disturbance.hpp"
#include "sim/summary.hpp"

namespace pcmpc::sim {

/// A step counts as a constraint violation when x is outside X, or the commanded u (before the
/// actuator's saturation) outside U, by a distance (Polytope::distance) above this (absolute);
/// smaller excursions are solver round-off, still reported in max_constraint_violation.
inline constexpr double kViolationTolerance = 1e-8;

struct RunResult {
  std::vector<hierarchy::StepRecord> steps;
  Eigen::MatrixXd x;  ///< n x (steps+1) states
  /// The counts; also the controller's name, whether the run is complete and, when a fault ended
  /// it early, why (summary.error; empty when it ran or was interrupted).
  RunSummary summary;
};

/// Runs `steps` steps of any controller on the plant sys.model plus the disturbance w (n x steps);
/// stops early (complete = false) when `interrupted` becomes true or a step fails with a
/// pcmpc::Error (a model fault, a non-finite state): then `error` says why.
RunResult runClosedLoop(hierarchy::Controller& c, const design::System& sys, const Eigen::VectorXd& x0,
                        const Eigen::MatrixXd& w, const std::atomic<bool>* interrupted = nullptr,
                        const std::function<void(int)>& progress = {});

}  // namespace pcmpc::sim
