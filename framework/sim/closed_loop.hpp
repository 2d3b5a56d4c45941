#pragma once
// Closed-loop simulation of a controller against a disturbance sequence, and its results.
#include <Eigen/Core>
#include <atomic>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "design/choices.hpp"
#include "hierarchy/stack.hpp"

namespace pcmpc::sim {

/// Disturbance sequence (n x steps): "uniform" in the box W, "vertices" of W at random, "zero",
/// or "file" (CSV, one row per step, n columns). Same seed, same sequence, for every controller.
Eigen::MatrixXd makeDisturbance(const nlohmann::json& spec, const sets::Polytope& W, int steps,
                                const std::string& baseDirectory);

/// A step counts as a constraint violation when x is outside X, or the commanded u (before the
/// actuator's saturation) outside U, by a distance (Polytope::distance) above this (absolute);
/// smaller excursions are solver round-off, still reported in max_constraint_violation.
inline constexpr double kViolationTolerance = 1e-8;

struct RunResult {
  std::string controller;
  std::vector<hierarchy::StepRecord> steps;
  Eigen::MatrixXd x;  ///< n x (steps+1) states
  bool complete = false;
  std::string error;  ///< why the run ended early (a fault); empty when it ran or was interrupted
  nlohmann::json summary;
};

/// Runs `steps` steps; stops early (complete = false) when `interrupted` becomes true or a step
/// fails with a pcmpc::Error (a model fault, a non-finite state): then `error` says why.
RunResult runClosedLoop(hierarchy::StackController& c, const design::System& sys, const Eigen::VectorXd& x0,
                        const Eigen::MatrixXd& w, const std::atomic<bool>* interrupted = nullptr,
                        const std::function<void(int)>& progress = {});

/// Writes DIR/<controller>/summary.json and trajectory.csv atomically (temporary file, then rename).
void writeResults(const std::string& dir, const RunResult& r, const std::vector<std::string>& levelNames);

/// Creates `dir` (and its parents) and checks that a file can be written in it; throws
/// pcmpc::Error naming the folder otherwise.
void ensureOutputDirectory(const std::string& dir);

/// Writes `text` to `path` atomically; throws pcmpc::Error naming the path on failure.
void writeFileAtomic(const std::string& path, const std::string& text);

/// median, p95, p99, max, mean and count of a sample (empty sample: zeros).
nlohmann::json timeStats(std::vector<double> v);

}  // namespace pcmpc::sim
