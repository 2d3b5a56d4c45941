#pragma once
// Primal-dual interior-point method for stage-structured QPs (solver/ocp_qp.hpp) whose Newton step
// is one Riccati recursion over the stages: Rao, Wright & Rawlings (1998), "Application of
// interior-point methods to model predictive control"; Mehrotra's predictor-corrector; one
// factorisation per iteration shared by the predictor and the corrector. Cost per iteration is
// linear in the horizon: O(N (nx^3 + nu^3 + nc (nx + nu)^2)).
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <chrono>
#include <vector>

#include "solver/ocp_qp.hpp"

namespace pcmpc::plugins {

/// The defaults are in plugin.cpp's option list (the one declaration).
struct RiccatiIpmOptions {
  int maxIterations;
  double tolerance;      ///< KKT residuals relative to the data and the terms' size
  double gapTolerance;   ///< duality gap s'lambda relative to 1 + |f|
  double timeLimit;      ///< seconds per solve, 0 for none
  bool screening;        ///< solve on a working set of rows first (exact: checked, then grown)
  int screeningRounds;   ///< working-set rounds before falling back to every row
};

class RiccatiIpm {
 public:
  explicit RiccatiIpm(RiccatiIpmOptions o) : opt_(o), optionTimeLimit_(o.timeLimit) {}
  /// A deadline budget in seconds (0: none) on top of the options' time limit.
  void setTimeLimit(double seconds) { opt_.timeLimit = solver::combinedTimeLimit(optionTimeLimit_, seconds); }
  solver::OcpQpSolution solve(const solver::OcpQp& p, const solver::OcpWarmStart* warm = nullptr);

 private:
  solver::OcpQpSolution interiorPoint(const solver::OcpQp& p, const solver::OcpWarmStart* warm,
                                      std::chrono::steady_clock::time_point t0);
  struct Stage {
    // iterate and step
    Eigen::VectorXd x, u, pi, lam, s, dx, du, dpi, dlam, ds, dsAff, dlamAff;
    // residuals: stationarity in x and u, dynamics into stage i+1, rows, complementarity
    Eigen::VectorXd rx, ru, re, rp, rc, sigma, gx, gu;
    // Riccati factors: P, p of the cost-to-go; K, k of the input law; Se; Re's Cholesky factor
    Eigen::MatrixXd P, K, Se, Qt, Rt, St, PA, PB, W;
    Eigen::VectorXd p, k, Pre, tmp;
    Eigen::LLT<Eigen::MatrixXd> llt;
  };
  void allocate(const solver::OcpQp& p);
  void residuals(const solver::OcpQp& p);
  bool factor(const solver::OcpQp& p);
  void solveStep(const solver::OcpQp& p);
  double maxStep() const;
  bool certifiesInfeasibility(const solver::OcpQp& p, double costScale) const;

  RiccatiIpmOptions opt_;
  double optionTimeLimit_ = 0.0;
  std::vector<Stage> w_;
  Eigen::LLT<Eigen::MatrixXd> llt0_;
  Eigen::MatrixXd P0_;
  Eigen::Index rows_ = 0;
  double termScale_ = 0.0;
  std::vector<Eigen::Index> lastShape_;              ///< rows per stage of the last screened solve
  std::vector<std::vector<Eigen::Index>> lastKeep_;  ///< its final working set
};

}  // namespace pcmpc::plugins
