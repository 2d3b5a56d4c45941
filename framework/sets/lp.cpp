#include "sets/lp.hpp"

#include <glpk.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <csetjmp>
#include <limits>
#include <string>
#include <vector>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::sets {

namespace {
// GLPK ends the process (abort) when one of its internal checks fails, e.g. the assertion
// "teta >= 0.0" of its dual simplex on a badly conditioned problem. Its error hook may jump back
// instead; GLPK's environment is then unusable and must be freed (glp_free_env), which frees every
// GLPK object of the thread. GLPK's environment is per thread, and so is this record.
struct GlpkThread {
  std::jmp_buf jump;
  bool armed = false;              // inside guardedSimplex: an internal error jumps back
  unsigned long generation = 0;    // incremented whenever the environment is freed
  unsigned long configured = ~0UL;  // generation whose environment has the hooks
  std::string output;              // what GLPK printed while armed (its error message)
};
thread_local GlpkThread glpk;

int captureOutput(void*, const char* s) {
  if (glpk.armed) glpk.output += s;
  return 1;  // GLPK prints nothing itself
}

void onGlpkError(void*) {
  if (glpk.armed) std::longjmp(glpk.jump, 1);
  // not armed: GLPK aborts, as without the hook
}

// The hooks, once per environment (a freed environment is made anew without them).
void configureGlpk() {
  if (glpk.configured == glpk.generation) return;
  glp_term_out(GLP_OFF);
  glp_term_hook(captureOutput, nullptr);
  glp_error_hook(onGlpkError, nullptr);
  glpk.configured = glpk.generation;
}

// glp_simplex, or -1 when GLPK stopped on an internal error (no C++ object lives between the
// setjmp and a jump back: the jump skips only GLPK's C frames).
int guardedSimplex(glp_prob* lp, const glp_smcp* parm) {
  glpk.output.clear();
  glpk.armed = true;
  if (setjmp(glpk.jump) != 0) {
    glpk.armed = false;
    return -1;
  }
  const int rc = glp_simplex(lp, parm);
  glpk.armed = false;
  return rc;
}

// After an internal error: frees the environment (every problem of this thread goes with it).
void resetGlpk() {
  glp_free_env();
  ++glpk.generation;
}
}  // namespace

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
  // The problem as given (rows scaled to unit infinity norm; b as set by setRowBound), kept so
  // that it can be made anew after GLPK's environment was freed.
  Eigen::MatrixXd A;  // scaled rows
  Eigen::VectorXd b, lo, hi;
  glp_prob* lp = nullptr;
  unsigned long generation = 0;  // of GLPK's environment that holds lp
  glp_smcp parm{};
  bool first = true;
  bool alive() const { return lp && generation == glpk.generation; }  // else freed with its environment
  ~Impl() {
    if (alive()) glp_delete_prob(lp);
  }
  void setRow(Eigen::Index i) const {
    if (std::isfinite(b(i)))
      glp_set_row_bnds(lp, static_cast<int>(i + 1), GLP_UP, 0.0, b(i));
    else  // +inf: a row that can never be active is left free
      glp_set_row_bnds(lp, static_cast<int>(i + 1), GLP_FR, 0.0, 0.0);
  }
  // (Re)creates the GLPK problem in the current environment.
  void build() {
    configureGlpk();
    const Eigen::Index m = A.rows(), n = A.cols();
    lp = glp_create_prob();
    generation = glpk.generation;
    first = true;
    glp_set_obj_dir(lp, GLP_MAX);
    if (m > 0) glp_add_rows(lp, static_cast<int>(m));
    if (n > 0) glp_add_cols(lp, static_cast<int>(n));
    for (Eigen::Index j = 0; j < n; ++j) {
      const bool hasLo = std::isfinite(lo(j)), hasHi = std::isfinite(hi(j));
      const int type = hasLo && hasHi ? (lo(j) == hi(j) ? GLP_FX : GLP_DB) : hasLo ? GLP_LO : hasHi ? GLP_UP : GLP_FR;
      glp_set_col_bnds(lp, static_cast<int>(j + 1), type, hasLo ? lo(j) : 0.0, hasHi ? hi(j) : 0.0);
    }
    std::vector<int> ia{0}, ja{0};
    std::vector<double> ar{0.0};
    for (Eigen::Index i = 0; i < m; ++i) {
      setRow(i);
      for (Eigen::Index j = 0; j < n; ++j)
        if (A(i, j) != 0.0) {
          ia.push_back(static_cast<int>(i + 1));
          ja.push_back(static_cast<int>(j + 1));
          ar.push_back(A(i, j));
        }
    }
    glp_load_matrix(lp, static_cast<int>(ar.size() - 1), ia.data(), ja.data(), ar.data());
  }
};

LinearProgram::LinearProgram(const Eigen::MatrixXd& A, const Eigen::VectorXd& b)
    : LinearProgram(A, b, Eigen::VectorXd::Constant(A.cols(), -std::numeric_limits<double>::infinity()),
                    Eigen::VectorXd::Constant(A.cols(), std::numeric_limits<double>::infinity())) {}

LinearProgram::LinearProgram(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lo,
                             const Eigen::VectorXd& hi)
    : impl_(std::make_unique<Impl>()), n_(A.cols()), m_(A.rows()) {
  requireSize(b, m_, "LinearProgram: right-hand side b");
  requireSize(lo, n_, "LinearProgram: lower bounds");
  requireSize(hi, n_, "LinearProgram: upper bounds");
  if (!A.allFinite()) throw NumericalError("LinearProgram: constraint matrix has non-finite entries");
  Impl& d = *impl_;
  d.A = Eigen::MatrixXd::Zero(m_, n_);
  d.b.resize(m_);
  d.lo = lo;
  d.hi = hi;
  rowScale_.assign(static_cast<size_t>(m_), 1.0);
  for (Eigen::Index i = 0; i < m_; ++i) {
    if (!(std::isfinite(b(i)) || b(i) > 0))
      throw NumericalError("LinearProgram: right-hand side is -inf or NaN in row " + std::to_string(i));
    // Rows are scaled to unit infinity norm (GLPK's own scaling gave wrong optima on reused
    // problems here); entries below 1e-13 of the row's largest are round-off and dropped.
    const double rowMax = n_ ? A.row(i).cwiseAbs().maxCoeff() : 0.0;
    const double scale = rowMax > 0 ? 1.0 / rowMax : 1.0;
    rowScale_[static_cast<size_t>(i)] = scale;
    d.b(i) = std::isfinite(b(i)) ? b(i) * scale : b(i);
    for (Eigen::Index j = 0; j < n_; ++j)
      if (std::abs(A(i, j)) > 1e-13 * rowMax) d.A(i, j) = A(i, j) * scale;
  }
  d.build();
  glp_init_smcp(&d.parm);
  d.parm.msg_lev = GLP_MSG_OFF;
  d.parm.presolve = GLP_OFF;
  d.parm.meth = GLP_DUALP;
  d.parm.tol_bnd = 1e-10;  // rows are normalised, so absolute tolerances are meaningful
  d.parm.tol_dj = 1e-10;
}

LinearProgram::~LinearProgram() = default;
LinearProgram::LinearProgram(LinearProgram&&) noexcept = default;
LinearProgram& LinearProgram::operator=(LinearProgram&&) noexcept = default;

void LinearProgram::setRowBound(Eigen::Index row, double b) {
  Impl& d = *impl_;
  d.b(row) = std::isfinite(b) ? b * rowScale_[static_cast<size_t>(row)] : b;
  if (d.alive()) d.setRow(row);  // else made anew with it at the next solve
}

LpResult LinearProgram::maximize(const Eigen::VectorXd& c) {
  requireSize(c, n_, "LinearProgram::maximize: objective");
  Impl& d = *impl_;
  LpResult out;
  // A problem whose environment was freed (after an internal error of GLPK, in this problem or
  // another one of the thread) is made anew; then the dual simplex from an advanced basis, the
  // primal one from a standard basis if that fails, and once more the primal one on a problem
  // made anew if GLPK stopped on an internal error.
  std::string error;  // GLPK's message, e.g. "Assertion failed: teta >= 0.0; Error detected in file ..."
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!d.alive()) d.build();
    configureGlpk();
    glp_prob* lp = d.lp;
    for (Eigen::Index j = 0; j < n_; ++j) glp_set_obj_coef(lp, static_cast<int>(j + 1), c(j));
    glp_smcp primal = d.parm;
    primal.meth = GLP_PRIMAL;
    int rc;
    if (attempt == 0) {
      if (d.first) {
        glp_adv_basis(lp, 0);
        d.first = false;
      }
      rc = guardedSimplex(lp, &d.parm);
      if (rc > 0) {
        // A singular or ill-conditioned basis: restart from a fresh basis with the primal method.
        glp_std_basis(lp);
        rc = guardedSimplex(lp, &primal);
      }
    } else {
      glp_std_basis(lp);
      rc = guardedSimplex(lp, &primal);
    }
    if (rc < 0) {
      error.clear();
      for (char ch : glpk.output) error += ch == '\n' ? std::string("; ") : std::string(1, ch);
      while (error.size() >= 2 && error.compare(error.size() - 2, 2, "; ") == 0) error.resize(error.size() - 2);
      spdlog::debug("the LP solver (GLPK) stopped on an internal error ({}); {}", error,
                    attempt == 0 ? "solving again with the primal simplex" : "the LP counts as failed");
      resetGlpk();
      continue;
    }
    if (rc != 0) return out;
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
  spdlog::warn("the LP solver (GLPK) stopped on an internal error twice ({}); the LP counts as failed", error);
  return out;
}

void releaseThreadLpResources() { resetGlpk(); }

}  // namespace pcmpc::sets
