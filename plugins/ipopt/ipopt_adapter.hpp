#pragma once
// Solves a pcmpc::solver::NlpProblem with Ipopt. Shared by the "ipopt" NLP plugin and the
// "ipopt" QP plugin. Ipopt's MUMPS (Debian 12) is not thread-safe: solves are serialised.
#include <memory>

#include "plugin/options.hpp"
#include "solver/nlp.hpp"
#include "solver/qp.hpp"

namespace pcmpc::plugins {

/// The defaults are in ipoptOptions() (the one declaration both plugins share).
struct IpoptOptions {
  int maxIterations;
  double tolerance;
  double wallTimeLimit;  ///< seconds, 0 = none (enforced from Ipopt's intermediate callback)
  bool exactHessian;     ///< false: limited-memory quasi-Newton
  int printLevel;        ///< Ipopt's print_level; output goes to spdlog at debug level
  bool constantDerivatives = false;  ///< QPs: Jacobian and Hessian constant (not an option: the QP plugin sets it)
};

/// The options both Ipopt plugins take.
const plugin::OptionList<IpoptOptions>& ipoptOptions();

/// The "ipopt" NLP solver; holds one IpoptApplication (created and initialised on the first
/// solve) for repeated solves.
class IpoptRunner final : public solver::NlpSolver {
 public:
  explicit IpoptRunner(const IpoptOptions& opt);
  ~IpoptRunner() override;
  IpoptRunner(const IpoptRunner&) = delete;
  IpoptRunner& operator=(const IpoptRunner&) = delete;
  std::string name() const override { return "ipopt"; }
  solver::NlpResult solve(const solver::NlpProblem& p, const solver::NlpWarmStart& warm) override;
  /// A deadline budget in seconds (0: none) on top of the options' time limit.
  bool setTimeLimit(double seconds) override {
    opt_.wallTimeLimit = solver::combinedTimeLimit(optionTimeLimit_, seconds);
    return true;
  }

 private:
  struct Impl;
  IpoptOptions opt_;
  double optionTimeLimit_ = 0.0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pcmpc::plugins
