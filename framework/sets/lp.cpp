#include "sets/lp.hpp"

#include <glpk.h>

#include <cmath>
#include <limits>
#include <vector>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::sets {

const char* toString(LpStatus s) {
  switch (s) {
    case LpStatus::Optimal: return "optimal";
    case LpStatus::Infeasible: return "infeasible";
    case LpStatus::Unbounded: return "unbounded";
    case LpStatus::Failed: return "failed";
  }
  return "?";
}

struct LinearProgram::Impl {
  glp_prob* lp = nullptr;
  glp_smcp parm{};
  bool first = true;
  ~Impl() {
    if (lp) glp_delete_prob(lp);
  }
};

LinearProgram::LinearProgram(const Eigen::MatrixXd& A, const Eigen::VectorXd& b)
    : LinearProgram(A, b, Eigen::VectorXd::Constant(A.cols(), -std::numeric_limits<double>::infinity()),
                    Eigen::VectorXd::Constant(A.cols(), std::numeric_limits<double>::infinity())) {}

LinearProgram::LinearProgram(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lo,
                             const Eigen::VectorXd& hi)
    : impl_(std::make_unique<Impl>()), n_(A.cols()), m_(A.rows()) {
  // GLPK prints to stdout by default; its environment (and this setting) is per thread
  thread_local const int quiet = glp_term_out(GLP_OFF);
  (void)quiet;
  requireSize(b, m_, "LinearProgram: right-hand side b");
  requireSize(lo, n_, "LinearProgram: lower bounds");
  requireSize(hi, n_, "LinearProgram: upper bounds");
  if (!A.allFinite()) throw NumericalError("LinearProgram: constraint matrix has non-finite entries");
  glp_prob* lp = glp_create_prob();
  impl_->lp = lp;
  glp_set_obj_dir(lp, GLP_MAX);
  if (m_ > 0) glp_add_rows(lp, static_cast<int>(m_));
  if (n_ > 0) glp_add_cols(lp, static_cast<int>(n_));
  for (Eigen::Index j = 0; j < n_; ++j) {
    const bool hasLo = std::isfinite(lo(j)), hasHi = std::isfinite(hi(j));
    const int type = hasLo && hasHi ? (lo(j) == hi(j) ? GLP_FX : GLP_DB) : hasLo ? GLP_LO : hasHi ? GLP_UP : GLP_FR;
    glp_set_col_bnds(lp, static_cast<int>(j + 1), type, hasLo ? lo(j) : 0.0, hasHi ? hi(j) : 0.0);
  }
  rowScale_.assign(static_cast<size_t>(m_), 1.0);
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0.0};
  for (Eigen::Index i = 0; i < m_; ++i) {
    // +inf right-hand sides are rows that can never be active: leave them free.
    const double rm = n_ ? A.row(i).cwiseAbs().maxCoeff() : 0.0;
    if (std::isfinite(b(i)))
      glp_set_row_bnds(lp, static_cast<int>(i + 1), GLP_UP, 0.0, b(i) / (rm > 0 ? rm : 1.0));
    else if (b(i) > 0)
      glp_set_row_bnds(lp, static_cast<int>(i + 1), GLP_FR, 0.0, 0.0);
    else
      throw NumericalError("LinearProgram: right-hand side is -inf or NaN in row " + std::to_string(i));
    // Rows are scaled to unit infinity norm (GLPK's own scaling gave wrong optima on reused
    // problems here); entries below 1e-13 of the row's largest are round-off and dropped.
    const double rowMax = n_ ? A.row(i).cwiseAbs().maxCoeff() : 0.0;
    const double scale = rowMax > 0 ? 1.0 / rowMax : 1.0;
    rowScale_[static_cast<size_t>(i)] = scale;
    for (Eigen::Index j = 0; j < n_; ++j) {
      if (std::abs(A(i, j)) > 1e-13 * rowMax) {
        ia.push_back(static_cast<int>(i + 1));
        ja.push_back(static_cast<int>(j + 1));
        ar.push_back(A(i, j) * scale);
      }
    }
  }
  glp_load_matrix(lp, static_cast<int>(ar.size() - 1), ia.data(), ja.data(), ar.data());
  glp_init_smcp(&impl_->parm);
  impl_->parm.msg_lev = GLP_MSG_OFF;
  impl_->parm.presolve = GLP_OFF;
  impl_->parm.meth = GLP_DUALP;
  impl_->parm.tol_bnd = 1e-10;  // rows are normalised, so absolute tolerances are meaningful
  impl_->parm.tol_dj = 1e-10;
}

LinearProgram::~LinearProgram() = default;
LinearProgram::LinearProgram(LinearProgram&&) noexcept = default;
LinearProgram& LinearProgram::operator=(LinearProgram&&) noexcept = default;

void LinearProgram::setRowBound(Eigen::Index row, double b) {
  if (std::isfinite(b))
    glp_set_row_bnds(impl_->lp, static_cast<int>(row + 1), GLP_UP, 0.0, b * rowScale_[static_cast<size_t>(row)]);
  else
    glp_set_row_bnds(impl_->lp, static_cast<int>(row + 1), GLP_FR, 0.0, 0.0);
}

LpResult LinearProgram::maximize(const Eigen::VectorXd& c) {
  requireSize(c, n_, "LinearProgram::maximize: objective");
  glp_prob* lp = impl_->lp;
  for (Eigen::Index j = 0; j < n_; ++j) glp_set_obj_coef(lp, static_cast<int>(j + 1), c(j));
  LpResult out;
  if (impl_->first) {
    glp_adv_basis(lp, 0);
    impl_->first = false;
  }
  int rc = glp_simplex(lp, &impl_->parm);
  if (rc != 0) {
    // A singular or ill-conditioned basis: restart from a fresh basis with the primal method.
    glp_std_basis(lp);
    glp_smcp p2 = impl_->parm;
    p2.meth = GLP_PRIMAL;
    rc = glp_simplex(lp, &p2);
    if (rc != 0) return out;
  }
  const int st = glp_get_status(lp);
  if (st == GLP_OPT) {
    out.status = LpStatus::Optimal;
    out.value = glp_get_obj_val(lp);
    out.x.resize(n_);
    for (Eigen::Index j = 0; j < n_; ++j) out.x(j) = glp_get_col_prim(lp, static_cast<int>(j + 1));
  } else if (st == GLP_NOFEAS || glp_get_prim_stat(lp) == GLP_NOFEAS) {
    out.status = LpStatus::Infeasible;
  } else if (st == GLP_UNBND || glp_get_dual_stat(lp) == GLP_NOFEAS) {
    out.status = LpStatus::Unbounded;
  }
  return out;
}

void releaseThreadLpResources() { glp_free_env(); }

}  // namespace pcmpc::sets
