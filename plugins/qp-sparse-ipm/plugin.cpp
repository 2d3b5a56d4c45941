// qp_solver plugin "sparse-ipm": a primal-dual interior-point method whose Newton step is a
// Riccati recursion over the stages of the uncondensed problem (riccati_ipm.hpp). Levels give it
// their stage-structured QP (QpSolver::staged); a dense QP is solved as a single stage after the
// equalities are eliminated.
#include <Eigen/Dense>

#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "riccati_ipm.hpp"

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
namespace solver = pcmpc::solver;

class SparseIpm final : public solver::QpSolver, public solver::StagedQpSolver {
 public:
  explicit SparseIpm(const pcmpc::plugins::RiccatiIpmOptions& o) : ipm_(o) {}
  std::string name() const override { return "sparse-ipm"; }
  solver::StagedQpSolver* staged() override { return this; }
  bool setTimeLimit(double seconds) override {
    ipm_.setTimeLimit(seconds);
    return true;
  }
  solver::OcpQpSolution solve(const solver::OcpQp& p, const solver::OcpWarmStart* warm) override {
    return ipm_.solve(p, warm);
  }

  // Dense QP: x = x_p + Z t over the null space of Aeq, then one stage with no dynamics.
  solver::QpSolution solve(const solver::QpProblem& p, const solver::QpWarmStart*) override {
    solver::checkShapes(p);
    const Index n = p.numVariables();
    VectorXd xp = VectorXd::Zero(n);
    MatrixXd Z = MatrixXd::Identity(n, n);
    solver::QpSolution out;
    if (p.Aeq.rows() > 0) {
      const Eigen::CompleteOrthogonalDecomposition<MatrixXd> cod(p.Aeq);
      xp = cod.solve(p.beq);
      if ((p.Aeq * xp - p.beq).lpNorm<Eigen::Infinity>() > 1e-9 * (1.0 + p.beq.lpNorm<Eigen::Infinity>())) {
        out.status = solver::QpStatus::Infeasible;  // inconsistent equalities
        return out;
      }
      const Eigen::FullPivHouseholderQR<MatrixXd> qr(p.Aeq.transpose());
      const MatrixXd Qf = qr.matrixQ();
      Z = Qf.rightCols(n - qr.rank());
    }
    solver::OcpQp ocp;
    ocp.stages.resize(1);
    solver::OcpStage& s = ocp.stages[0];
    s.Q = Z.transpose() * p.H * Z;
    s.q = Z.transpose() * (p.H * xp + p.g);
    s.R.resize(0, 0);
    s.r.resize(0);
    s.S.resize(0, Z.cols());
    if (p.Ain.rows()) {
      s.C = p.Ain * Z;
      s.d = p.bin - p.Ain * xp;
    } else {
      s.C.resize(0, Z.cols());
      s.d.resize(0);
    }
    const solver::OcpQpSolution r = ipm_.solve(ocp);
    out.status = r.status;
    out.iterations = r.iterations;
    out.x = xp + Z * r.x[0];
    out.objective = 0.5 * out.x.dot(p.H * out.x) + p.g.dot(out.x);
    out.lambdaIn = r.lambda[0];
    if (p.Aeq.rows()) {  // H x + g + Aeq' mu + Ain' lambda = 0
      VectorXd rhs = -(p.H * out.x + p.g);
      if (p.Ain.rows()) rhs -= p.Ain.transpose() * out.lambdaIn;
      out.lambdaEq = p.Aeq.transpose().completeOrthogonalDecomposition().solve(rhs);
    }
    if (p.Ain.rows()) {
      const VectorXd slack = p.bin - p.Ain * out.x;
      for (Index j = 0; j < slack.size(); ++j)
        if (out.lambdaIn(j) > slack(j)) out.activeSet.push_back(static_cast<int>(j));
    }
    return out;
  }

 private:
  pcmpc::plugins::RiccatiIpm ipm_;
};

using Options = pcmpc::plugins::RiccatiIpmOptions;
using pcmpc::plugin::above;
using pcmpc::plugin::atLeast;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .integer("max_iterations", &Options::maxIterations, 100, "cap on interior-point iterations (each one Riccati factorisation)",
                 atLeast(1))
        .number("tolerance", &Options::tolerance, 1e-8,
                "stationarity and primal residuals, relative to the data and to the size of their terms", above(0))
        .number("gap_tolerance", &Options::gapTolerance, 1e-10, "duality gap s'lambda, relative to 1 + |objective|", above(0))
        .number("time_limit", &Options::timeLimit, 0, "seconds per solve, 0 for none", atLeast(0))
        .flag("screening", &Options::screening, false,
              "experimental: with a warm start, solve first on a working set of rows (nx + nu + 1 nearest per stage, the violated "
              "ones, the previous solve's final set), then add the most violated rows of each stage and solve again until every row "
              "holds (exact; pays when few rounds are needed)")
        .integer("screening_rounds", &Options::screeningRounds, 8, "working-set rounds before every row is taken", atLeast(1));

}  // namespace

PCMPC_QP_SOLVER_PLUGIN(SparseIpm, "sparse-ipm", "1.0.0",
             "stage-structured convex QPs by a primal-dual interior-point method with a Riccati recursion per "
             "Newton step (cost linear in the horizon; dense QPs as one stage)",
             kOptions)
