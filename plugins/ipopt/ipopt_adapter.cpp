#include "ipopt_adapter.hpp"

#include <IpIpoptApplication.hpp>
#include <IpJournalist.hpp>
#include <IpTNLP.hpp>
#include <IpSolveStatistics.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <mutex>

namespace pcmpc::plugins {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using Ipopt::Index;
using Ipopt::Number;

const plugin::OptionList<IpoptOptions>& ipoptOptions() {
  using plugin::above;
  using plugin::atLeast;
  static const plugin::OptionList<IpoptOptions> list =
      plugin::OptionList<IpoptOptions>()
          .integer("max_iterations", &IpoptOptions::maxIterations, 3000, "Ipopt max_iter", atLeast(1))
          .number("tolerance", &IpoptOptions::tolerance, 1e-8, "Ipopt tol", above(0))
          .number("time_limit", &IpoptOptions::wallTimeLimit, 0, "wall-clock seconds per solve, 0 for none", atLeast(0))
          .choice<bool>("hessian", &IpoptOptions::exactHessian, {{"exact", true}, {"limited-memory", false}}, "exact",
                        "exact Hessian of the Lagrangian, or L-BFGS")
          .integer("print_level", &IpoptOptions::printLevel, 0,
                   "Ipopt print_level; the output goes to the log at debug level (--verbose)", plugin::between(0, 12));
  return list;
}

namespace {

// Routes Ipopt's output into spdlog (debug level), silent unless --verbose.
class SpdlogJournal : public Ipopt::Journal {
 public:
  SpdlogJournal() : Ipopt::Journal("spdlog", Ipopt::J_ITERSUMMARY) {}

 protected:
  void PrintImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* str) override { buffer_ += str; flushLines(); }
  void PrintfImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* fmt, va_list ap) override {
    char buf[2048];
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    buffer_ += buf;
    flushLines();
  }
  void FlushBufferImpl() override {
    if (!buffer_.empty()) spdlog::debug("ipopt: {}", buffer_);
    buffer_.clear();
  }

 private:
  void flushLines() {
    size_t pos;
    while ((pos = buffer_.find('\n')) != std::string::npos) {
      if (pos > 0) spdlog::debug("ipopt: {}", buffer_.substr(0, pos));
      buffer_.erase(0, pos + 1);
    }
  }
  std::string buffer_;
};

class Adapter : public Ipopt::TNLP {
 public:
  Adapter(const solver::NlpProblem& p, const solver::NlpWarmStart& w, const IpoptOptions& o)
      : p_(p), w_(w), opt_(o), n_(p.numVariables()), m_(p.numConstraints()), J_(m_, n_), H_(n_, n_), xv_(n_),
        grad_(n_), c_(m_), lam_(m_) {
    start_ = std::chrono::steady_clock::now();
  }
  solver::NlpResult result;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = static_cast<Index>(n_);
    m = static_cast<Index>(m_);
    nnz_jac = static_cast<Index>(n_ * m_);
    nnz_h = static_cast<Index>(n_ * (n_ + 1) / 2);
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    VectorXd a, b, c, d;
    p_.bounds(a, b, c, d);
    for (Eigen::Index i = 0; i < n_; ++i) {
      xl[i] = std::isfinite(a(i)) ? a(i) : -2e19;
      xu[i] = std::isfinite(b(i)) ? b(i) : 2e19;
    }
    for (Eigen::Index i = 0; i < m_; ++i) {
      gl[i] = std::isfinite(c(i)) ? c(i) : -2e19;
      gu[i] = std::isfinite(d(i)) ? d(i) : 2e19;
    }
    return true;
  }
  bool get_starting_point(Index, bool init_x, Number* x, bool init_z, Number* zl, Number* zu, Index, bool init_l,
                          Number* l) override {
    if (init_x)
      for (Eigen::Index i = 0; i < n_; ++i) x[i] = w_.x.size() == n_ ? w_.x(i) : 0.0;
    if (init_z)
      for (Eigen::Index i = 0; i < n_; ++i) {
        zl[i] = w_.zl.size() == n_ ? w_.zl(i) : 0.0;
        zu[i] = w_.zu.size() == n_ ? w_.zu(i) : 0.0;
      }
    if (init_l)
      for (Eigen::Index i = 0; i < m_; ++i) l[i] = w_.lambda.size() == m_ ? w_.lambda(i) : 0.0;
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    xv_ = Eigen::Map<const VectorXd>(x, n_);
    f = p_.objective(xv_);
    return std::isfinite(f);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    xv_ = Eigen::Map<const VectorXd>(x, n_);
    p_.gradient(xv_, grad_);
    Eigen::Map<VectorXd>(g, n_) = grad_;
    return grad_.allFinite();
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    xv_ = Eigen::Map<const VectorXd>(x, n_);
    p_.constraints(xv_, c_);
    Eigen::Map<VectorXd>(g, m_) = c_;
    return c_.allFinite();
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* iRow, Index* jCol, Number* values) override {
    if (!values) {
      Index k = 0;
      for (Eigen::Index i = 0; i < m_; ++i)
        for (Eigen::Index j = 0; j < n_; ++j, ++k) {
          iRow[k] = static_cast<Index>(i);
          jCol[k] = static_cast<Index>(j);
        }
      return true;
    }
    xv_ = Eigen::Map<const VectorXd>(x, n_);
    p_.jacobian(xv_, J_);
    Index k = 0;
    for (Eigen::Index i = 0; i < m_; ++i)
      for (Eigen::Index j = 0; j < n_; ++j) values[k++] = J_(i, j);
    return J_.allFinite();
  }
  bool eval_h(Index, const Number* x, bool, Number sigma, Index, const Number* lambda, bool, Index, Index* iRow,
              Index* jCol, Number* values) override {
    if (!values) {
      Index k = 0;
      for (Eigen::Index i = 0; i < n_; ++i)
        for (Eigen::Index j = 0; j <= i; ++j, ++k) {
          iRow[k] = static_cast<Index>(i);
          jCol[k] = static_cast<Index>(j);
        }
      return true;
    }
    xv_ = Eigen::Map<const VectorXd>(x, n_);
    lam_ = Eigen::Map<const VectorXd>(lambda, m_);
    if (!p_.hessian(xv_, sigma, lam_, H_)) return false;
    Index k = 0;
    for (Eigen::Index i = 0; i < n_; ++i)
      for (Eigen::Index j = 0; j <= i; ++j) values[k++] = H_(i, j);
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number, Number, Number, Number,
                             Index, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    if (opt_.wallTimeLimit <= 0) return true;
    timedOut_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count() > opt_.wallTimeLimit;
    return !timedOut_;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index, const Number* x, const Number* zl, const Number* zu, Index,
                         const Number*, const Number* lambda, Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    using Ipopt::SolverReturn;
    switch (status) {
      case Ipopt::SUCCESS:
      case Ipopt::STOP_AT_ACCEPTABLE_POINT: result.status = solver::NlpStatus::Optimal; break;
      case Ipopt::LOCAL_INFEASIBILITY: result.status = solver::NlpStatus::Infeasible; break;
      case Ipopt::MAXITER_EXCEEDED: result.status = solver::NlpStatus::IterationLimit; break;
      case Ipopt::CPUTIME_EXCEEDED: result.status = solver::NlpStatus::TimeLimit; break;
      case Ipopt::USER_REQUESTED_STOP:
        result.status = timedOut_ ? solver::NlpStatus::TimeLimit : solver::NlpStatus::Failed;
        break;
      default: result.status = solver::NlpStatus::Failed;
    }
    result.x = Eigen::Map<const VectorXd>(x, n_);
    result.zl = Eigen::Map<const VectorXd>(zl, n_);
    result.zu = Eigen::Map<const VectorXd>(zu, n_);
    result.lambda = Eigen::Map<const VectorXd>(lambda, m_);
    result.objective = obj;
  }

 private:
  const solver::NlpProblem& p_;
  const solver::NlpWarmStart& w_;
  IpoptOptions opt_;
  Eigen::Index n_, m_;
  MatrixXd J_, H_;
  VectorXd xv_, grad_, c_, lam_;
  std::chrono::steady_clock::time_point start_;
  bool timedOut_ = false;
};

std::mutex& ipoptMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

struct IpoptRunner::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  bool initialized = false;
};

IpoptRunner::IpoptRunner(const IpoptOptions& opt)
    : opt_(opt), optionTimeLimit_(opt.wallTimeLimit), impl_(std::make_unique<Impl>()) {}
IpoptRunner::~IpoptRunner() {
  std::lock_guard<std::mutex> lock(ipoptMutex());
  impl_.reset();
}

solver::NlpResult IpoptRunner::solve(const solver::NlpProblem& p, const solver::NlpWarmStart& warm) {
  std::lock_guard<std::mutex> lock(ipoptMutex());
  const IpoptOptions& opt = opt_;
  if (!impl_->initialized) {
    // one application per solver object: creating it (and MUMPS) per solve cost ~10 ms
    impl_->app = new Ipopt::IpoptApplication(false);
    Ipopt::SmartPtr<Ipopt::Journal> j = new SpdlogJournal();
    j->SetAllPrintLevels(static_cast<Ipopt::EJournalLevel>(opt.printLevel));
    impl_->app->Jnlst()->AddJournal(j);
    auto o = impl_->app->Options();
    o->SetIntegerValue("print_level", opt.printLevel);
    o->SetStringValue("sb", "yes");
    o->SetIntegerValue("max_iter", opt.maxIterations);
    o->SetNumericValue("tol", opt.tolerance);
    // MUMPS allocates its workspace per factorisation; its default +1000 % made small problems
    // spend most of their time faulting in fresh pages
    o->SetIntegerValue("mumps_mem_percent", 20);
    if (opt.constantDerivatives) {
      o->SetStringValue("jac_c_constant", "yes");
      o->SetStringValue("jac_d_constant", "yes");
      o->SetStringValue("hessian_constant", "yes");
      o->SetStringValue("mehrotra_algorithm", "yes");
      o->SetNumericValue("bound_relax_factor", 0.0);  // default 1e-8 relaxes every constraint
    }
    if (impl_->app->Initialize() != Ipopt::Solve_Succeeded) {
      solver::NlpResult r;
      r.status = solver::NlpStatus::Failed;
      return r;
    }
    impl_->initialized = true;
  }
  auto o = impl_->app->Options();
  Eigen::MatrixXd Htest(p.numVariables(), p.numVariables());
  const bool hasHessian = p.hessian(warm.x.size() == p.numVariables() ? warm.x : VectorXd::Zero(p.numVariables()), 1.0,
                                    VectorXd::Zero(p.numConstraints()), Htest);
  o->SetStringValue("hessian_approximation", opt.exactHessian && hasHessian ? "exact" : "limited-memory");
  const bool warmDual = warm.lambda.size() == p.numConstraints() && warm.x.size() == p.numVariables() && p.numConstraints() > 0;
  o->SetStringValue("warm_start_init_point", warmDual ? "yes" : "no");
  if (warmDual) {
    o->SetNumericValue("warm_start_bound_push", 1e-9);
    o->SetNumericValue("warm_start_mult_bound_push", 1e-9);
    o->SetNumericValue("mu_init", 1e-6);
  } else {
    o->SetNumericValue("mu_init", 0.1);
  }
  Ipopt::SmartPtr<Adapter> nlp = new Adapter(p, warm, opt);
  const Ipopt::ApplicationReturnStatus st = impl_->app->OptimizeTNLP(nlp);
  solver::NlpResult r = nlp->result;
  if (r.x.size() == 0) r.x = warm.x;
  if (st == Ipopt::Infeasible_Problem_Detected) r.status = solver::NlpStatus::Infeasible;
  r.iterations = Ipopt::IsValid(impl_->app->Statistics()) ? impl_->app->Statistics()->IterationCount() : 0;
  if (r.x.size() == p.numVariables() && r.lambda.size() == p.numConstraints()) {
    // residuals at the returned point, in the problem's own units (Ipopt's are scaled)
    VectorXd xl, xu, gl, gu, c, grad;
    Eigen::MatrixXd J;
    p.bounds(xl, xu, gl, gu);
    p.constraints(r.x, c);
    p.gradient(r.x, grad);
    p.jacobian(r.x, J);
    double viol = 0.0;
    for (Eigen::Index i = 0; i < c.size(); ++i) viol = std::max({viol, c(i) - gu(i), gl(i) - c(i)});
    for (Eigen::Index i = 0; i < r.x.size(); ++i) viol = std::max({viol, r.x(i) - xu(i), xl(i) - r.x(i)});
    r.primalResidual = viol;
    VectorXd dual = grad + J.transpose() * r.lambda;
    if (r.zl.size() == r.x.size() && r.zu.size() == r.x.size()) dual += r.zu - r.zl;
    r.dualResidual = dual.lpNorm<Eigen::Infinity>();
  }
  return r;
}

}  // namespace pcmpc::plugins
