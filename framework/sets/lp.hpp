#pragma once
// Small dense linear programs  max c'x  s.t.  A x <= b  (x free), solved with GLPK's simplex.
// The problem object is kept between solves so that re-solving with a new objective is cheap.
#include <Eigen/Core>
#include <memory>
#include <vector>

namespace pcmpc::sets {

enum class LpStatus { Optimal, Infeasible, Unbounded, Failed };

const char* toString(LpStatus s);

struct LpResult {
  LpStatus status = LpStatus::Failed;
  double value = 0.0;  ///< objective value at x when Optimal
  Eigen::VectorXd x;   ///< maximiser when Optimal
};

class LinearProgram {
 public:
  /// Feasible set {x : A x <= b}. Optional box bounds lo <= x <= hi (use +-inf for none).
  LinearProgram(const Eigen::MatrixXd& A, const Eigen::VectorXd& b);
  LinearProgram(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lo,
                const Eigen::VectorXd& hi);
  ~LinearProgram();
  LinearProgram(LinearProgram&&) noexcept;
  LinearProgram& operator=(LinearProgram&&) noexcept;
  LinearProgram(const LinearProgram&) = delete;
  LinearProgram& operator=(const LinearProgram&) = delete;

  /// max c'x over the feasible set.
  LpResult maximize(const Eigen::VectorXd& c);
  /// Replace the right-hand side of one row (+inf frees the row).
  void setRowBound(Eigen::Index row, double b);

  Eigen::Index numVariables() const { return n_; }
  Eigen::Index numRows() const { return m_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Eigen::Index n_ = 0;
  Eigen::Index m_ = 0;
  std::vector<double> rowScale_;
};

/// Frees GLPK's environment of the calling thread (call at the end of a worker thread that
/// solved LPs; no LinearProgram of this thread may be alive).
void releaseThreadLpResources();

}  // namespace pcmpc::sets
