#pragma once
// Solves a pcmpc::solver::NlpProblem with Ipopt. Shared by the "ipopt" NLP plugin and the
// "ipopt" QP plugin. Ipopt's MUMPS (Debian 12) is not thread-safe: solves are serialised.
#include <memory>
#include <nlohmann/json.hpp>

#include "solver/nlp.hpp"
#include "solver/qp.hpp"

namespace pcmpc::plugins {

struct IpoptOptions {
  int maxIterations = 3000;
  double tolerance = 1e-8;
  double wallTimeLimit = 0.0;  ///< seconds, 0 = none (enforced from Ipopt's intermediate callback)
  bool exactHessian = true;    ///< false: limited-memory quasi-Newton
  int printLevel = 0;          ///< Ipopt's print_level; output goes to spdlog at debug level
  bool constantDerivatives = false;  ///< QPs: Jacobian and Hessian constant
  static IpoptOptions fromJson(const nlohmann::json& o);
};

/// Holds one IpoptApplication (created and initialised on the first solve) for repeated solves.
class IpoptRunner {
 public:
  explicit IpoptRunner(const IpoptOptions& opt);
  ~IpoptRunner();
  IpoptRunner(const IpoptRunner&) = delete;
  IpoptRunner& operator=(const IpoptRunner&) = delete;
  solver::NlpResult solve(const solver::NlpProblem& p, const solver::NlpWarmStart& warm);
  /// A deadline budget in seconds (0: none) on top of the options' time limit.
  void setTimeLimit(double seconds) { opt_.wallTimeLimit = solver::combinedTimeLimit(optionTimeLimit_, seconds); }

 private:
  struct Impl;
  IpoptOptions opt_;
  double optionTimeLimit_ = 0.0;
  std::unique_ptr<Impl> impl_;
};

/// The options schema both Ipopt plugins share.
const char* ipoptOptionsSchema();

}  // namespace pcmpc::plugins
