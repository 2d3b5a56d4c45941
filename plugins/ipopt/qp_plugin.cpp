// qp_solver plugin "ipopt": the reference QP solver the fast one is tested against.
#include "ipopt_adapter.hpp"
#include "plugin/plugin_api.hpp"
#include "solver/qp.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// A QP seen as an NLP: constraints [Aeq; Ain] with bounds [beq, beq] and [-inf, bin].
class QpAsNlp final : public pcmpc::solver::NlpProblem {
 public:
  explicit QpAsNlp(const pcmpc::solver::QpProblem& p) : p_(p) {}
  Eigen::Index numVariables() const override { return p_.H.rows(); }
  Eigen::Index numConstraints() const override { return p_.beq.size() + p_.bin.size(); }
  void bounds(VectorXd& xl, VectorXd& xu, VectorXd& gl, VectorXd& gu) const override {
    const double inf = std::numeric_limits<double>::infinity();
    xl = VectorXd::Constant(numVariables(), -inf);
    xu = VectorXd::Constant(numVariables(), inf);
    gl.resize(numConstraints());
    gu.resize(numConstraints());
    gl << p_.beq, VectorXd::Constant(p_.bin.size(), -inf);
    gu << p_.beq, p_.bin;
  }
  double objective(const VectorXd& x) const override { return 0.5 * x.dot(p_.H * x) + p_.g.dot(x); }
  void gradient(const VectorXd& x, VectorXd& g) const override { g = p_.H * x + p_.g; }
  void constraints(const VectorXd& x, VectorXd& c) const override {
    c.resize(numConstraints());
    if (p_.beq.size()) c.head(p_.beq.size()) = p_.Aeq * x;
    if (p_.bin.size()) c.tail(p_.bin.size()) = p_.Ain * x;
  }
  void jacobian(const VectorXd&, MatrixXd& J) const override {
    J.resize(numConstraints(), numVariables());
    if (p_.beq.size()) J.topRows(p_.beq.size()) = p_.Aeq;
    if (p_.bin.size()) J.bottomRows(p_.bin.size()) = p_.Ain;
  }
  bool hessian(const VectorXd&, double sigma, const VectorXd&, MatrixXd& H) const override {
    H = sigma * p_.H;
    return true;
  }

 private:
  const pcmpc::solver::QpProblem& p_;
};

class IpoptQp final : public pcmpc::solver::QpSolver {
 public:
  explicit IpoptQp(const pcmpc::plugins::IpoptOptions& o) : runner_(qpOptions(o)) {}
  static pcmpc::plugins::IpoptOptions qpOptions(pcmpc::plugins::IpoptOptions opt) {
    opt.constantDerivatives = true;
    return opt;
  }
  std::string name() const override { return "ipopt"; }
  bool setTimeLimit(double seconds) override {
    runner_.setTimeLimit(seconds);
    return true;
  }
  pcmpc::solver::QpSolution solve(const pcmpc::solver::QpProblem& p, const pcmpc::solver::QpWarmStart*) override {
    pcmpc::solver::checkShapes(p);
    const QpAsNlp nlp(p);
    pcmpc::solver::NlpWarmStart w;
    w.x = VectorXd::Zero(p.H.rows());
    const auto r = runner_.solve(nlp, w);
    pcmpc::solver::QpSolution s;
    using pcmpc::solver::NlpStatus;
    using pcmpc::solver::QpStatus;
    s.status = r.status == NlpStatus::Optimal          ? QpStatus::Optimal
               : r.status == NlpStatus::Infeasible     ? QpStatus::Infeasible
               : r.status == NlpStatus::IterationLimit ? QpStatus::IterationLimit
               : r.status == NlpStatus::TimeLimit      ? QpStatus::TimeLimit
                                                       : QpStatus::NumericalFailure;
    s.x = r.x;
    s.iterations = r.iterations;
    s.objective = nlp.objective(r.x);
    // Ipopt's multipliers: grad f + J' lambda = 0 with lambda >= 0 on active upper bounds
    if (r.lambda.size() == nlp.numConstraints()) {
      s.lambdaEq = r.lambda.head(p.beq.size());
      s.lambdaIn = r.lambda.tail(p.bin.size()).cwiseMax(0.0);
      for (Eigen::Index i = 0; i < s.lambdaIn.size(); ++i)
        if (s.lambdaIn(i) > 1e-8) s.activeSet.push_back(static_cast<int>(i));
    }
    return s;
  }

 private:
  pcmpc::plugins::IpoptRunner runner_;
};

}  // namespace

PCMPC_QP_SOLVER_PLUGIN(IpoptQp, "ipopt", "1.0.0", "QPs through Ipopt's interior-point method (reference solver; slow per solve)",
                       pcmpc::plugins::ipoptOptions())
