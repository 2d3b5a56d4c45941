#pragma once
// Solves a pcmpc::solver::NlpProblem with Ipopt. Shared by the "ipopt" NLP plugin and the
// "ipopt" QP plugin. Ipopt's MUMPS (Debian 12) is not thread-safe: solves are serialised.
#include <nlohmann/json.hpp>

#include "solver/nlp.hpp"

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

solver::NlpResult solveWithIpopt(const solver::NlpProblem& p, const solver::NlpWarmStart& warm, const IpoptOptions& opt);

/// The options schema both Ipopt plugins share.
const char* ipoptOptionsSchema();

}  // namespace pcmpc::plugins
