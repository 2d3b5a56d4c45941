#pragma once
// Dual active-set QP solver of Goldfarb & Idnani (1983) for strictly convex dense QPs.
// Numerically stable form: H = L L', J = L^{-T} Q, J' N_A = [R; 0] with Givens updates.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <chrono>
#include <vector>

#include "solver/qp.hpp"

namespace pcmpc::plugins {

/// The plugin's defaults are in plugin.cpp's option list (the one declaration); the SQP plugin
/// gives all of them.
struct GoldfarbIdnaniOptions {
  int maxIterations;
  double tolerance;             ///< primal feasibility, relative to 1 + |b_i| + |x|_inf
  double timeLimit;             ///< seconds, 0 = none
  double kktTolerance;          ///< the returned point's KKT residual must be below this
  /// Distinct Hessians whose factorisation is kept (0: factorise every solve, e.g. an SQP's
  /// changing Hessians).
  size_t keptFactorizations = 8;
};

/// The "dense-active-set" QP solver (a plugin as it stands, and the SQP's QP solver).
class GoldfarbIdnani final : public solver::QpSolver {
 public:
  explicit GoldfarbIdnani(const GoldfarbIdnaniOptions& opt) : opt_(opt), optionTimeLimit_(opt.timeLimit) {}
  std::string name() const override { return "dense-active-set"; }
  /// A deadline budget in seconds (0: none) on top of the options' time limit.
  bool setTimeLimit(double seconds) override {
    opt_.timeLimit = solver::combinedTimeLimit(optionTimeLimit_, seconds);
    return true;
  }
  /// Factorises H now (kept among the last keptFactorizations Hessians; a solve with an equal H
  /// reuses it). A Hessian that is not positive definite is left to the solve, which reports it.
  void prepare(const Eigen::MatrixXd& H) override {
    if (opt_.keptFactorizations > 0 && H.rows() == H.cols()) factorize(H);
  }
  /// The same, and for a problem with a matricesId the rows' norms kept under it.
  void prepare(const solver::QpProblem& p) override;
  long factorizations() const override { return factorizations_count_; }
  /// Every problem's last face forgotten (their buffers kept): the next warm starts begin from L^{-T}.
  void reset() override {
    for (auto& f : faces_) f.serial = -1;
  }
  /// Warm starts that began from the problem's last face (diagnostics and tests).
  long hotStarts() const { return hotStarts_; }
  /// Hot starts that ended without an optimum and were solved again from L^{-T}.
  long hotRetries() const { return hotRetries_; }
  bool keepsMatrices() const override { return opt_.keptFactorizations > 0; }
  solver::QpSolution solve(const solver::QpProblem& p, const solver::QpWarmStart* warm) override;
  /// The same into `out` (its buffers reused: no allocation once the sizes have been seen).
  void solveInto(const solver::QpProblem& p, const solver::QpWarmStart* warm, solver::QpSolution& out) override;

 private:
  bool addToFactorization(const Eigen::Ref<const Eigen::VectorXd>& normal);  // false when linearly dependent
  void dropFromFactorization(int k);
  /// One solve; returns whether it began hot (from the problem's last face, allowHot permitting).
  /// Its time budget runs from t0 and its iteration count from iterationsBefore (a retry's).
  bool solveOnce(const solver::QpProblem& p, const solver::QpWarmStart* warm, solver::QpSolution& out, bool allowHot,
                 std::chrono::steady_clock::time_point t0, int iterationsBefore);
  void facePoint();  // x, u from the current active set (warm start)
  void normalOf(Eigen::Index c, const solver::QpProblem& p);  // normal_ = constraint c's unit normal
  /// solver::kktResidual's measure from the method's own data (Ain x of the last pass, the active rows)
  double kktResidual(const solver::QpProblem& p, const solver::QpSolution& out, Eigen::Index mIn);
  void resize(Eigen::Index n, Eigen::Index m);
  /// throws Error when the problem's QpProblem::rowProduct disagrees with its Ain (checked at prepare)
  static void checkRowProduct(const solver::QpProblem& p);

  GoldfarbIdnaniOptions opt_;
  double optionTimeLimit_ = 0.0;
  // Set up once per Hessian (DESIGN section 8): the factorisation H = L L' and J0 = L^{-T} of the
  // last few distinct Hessians. A level's condensed Hessian depends only on its role and blocking
  // phase, so a stack's solves reuse a handful of them; an exactly equal H is the key.
  struct Factorization {
    Eigen::MatrixXd H, J0;
    Eigen::LLT<Eigen::MatrixXd> llt;
    std::uint64_t matricesId = 0;  ///< QpProblem::matricesId of the last problem solved with this H (0: none)
    long serial = 0;               ///< which factorisation this is (a Face names the one it was built on)
  };
  // What is derived from the rows of a problem whose matrices the caller keeps (QpProblem::
  // matricesId): the inequalities' norms (1 for a zero row), their inverses, the trailing zero rows.
  struct RowNorms {
    std::uint64_t id = 0;
    Eigen::VectorXd norm, inv;
    Eigen::Index zeroTail = 0;
  };
  std::vector<RowNorms> rowNorms_;  ///< most recently used last, at most keptFactorizations
  const RowNorms* knownRows(const solver::QpProblem& p);  ///< p's, if kept
  void keepRows(const solver::QpProblem& p, const Eigen::Ref<const Eigen::VectorXd>& norms, Eigen::Index zeroTail);
  static Eigen::Index rowNorms(const Eigen::MatrixXd& Ain, Eigen::Ref<Eigen::VectorXd> rn);  ///< returns the zero tail
  // The factorisation of the last face of a problem with a matricesId (J = L^{-T} Q, R and the
  // active rows in their order, at the end of its last solve): the next solve's warm start starts
  // from it, drops the rows the warm start does not name and adds the ones it lacks (a hot start:
  // updates of a QR factorisation instead of one per row). Kept for at most keptFactorizations
  // ids, most recently used last; a face is rebuilt from J0 after kFaceReuses hot starts in a row.
  struct Face {
    std::uint64_t id = 0;
    long serial = -1;  ///< Factorization::serial it belongs to (-1: none kept)
    int q = 0, reuses = 0;
    Eigen::MatrixXd J, R;
    std::vector<int> active;
  };
  static constexpr int kFaceReuses = 100;
  std::vector<Face> faces_;
  Face* faceOf(std::uint64_t id, Eigen::Index n);  ///< id's entry (made, or an old one's buffers taken, when new)
  void hotStart(const solver::QpProblem& p, const solver::QpWarmStart& warm);  ///< the face (restored) made the warm start's
  std::vector<unsigned char> mark_;  ///< per constraint, during a hot start (all 0 between solves)
  long factorizationSerial_ = 0, hotStarts_ = 0, hotRetries_ = 0;
  std::vector<Factorization> factorizations_;  ///< most recently used last
  Factorization scratch_;                      ///< keptFactorizations == 0
  Factorization* factorize(const Eigen::MatrixXd& H, std::uint64_t matricesId = 0);
  Factorization* llt_ = nullptr;
  long factorizations_count_ = 0;
  // workspace, reused across solves of the same size
  Eigen::MatrixXd J_, R_;
  // b0_: right-hand sides in ">=" form divided by the row norms; s_: A x of the last pass
  Eigen::VectorXd b0_, rowNorm_, x_, z_, d_, r_, u_, s_, gvec_, bA_, y1_, J2g_, tmp_, normal_;
  Eigen::VectorXd invNorm_, thr_, d2_;  // per inequality: 1 / |a_i|, tolerance (1 + |b0_i|), distance
  std::vector<Eigen::Index> skipped_;  ///< rows set aside in this solve (round-off on a degenerate face)
  std::vector<int> active_;    // constraint indices (0..meq-1 equalities, then inequalities)
  Eigen::Index n_ = 0, meq_ = 0, m_ = 0;
  int q_ = 0;
};

}  // namespace pcmpc::plugins
