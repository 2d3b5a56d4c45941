// Unit: the qp_solver plugin "sparse-ipm" (Riccati interior point) on stage-structured QPs:
// against the dense active-set solver and Ipopt on the same problem written densely, and against
// an independent stage-wise KKT check where the dense form is too large.
#include <gtest/gtest.h>

#include "test_config.hpp"

#include <Eigen/Dense>
#include <random>
#include <spdlog/spdlog.h>

#include "plugin/registry.hpp"
#include "solver/ocp_qp.hpp"

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;
using solver::OcpQp;
using solver::OcpStage;
using solver::QpStatus;

namespace {
std::shared_ptr<solver::QpSolver> load(const std::string& name, nlohmann::json opts = nlohmann::json::object()) {
  return plugin::Registry().create<solver::QpSolver>(name, opts);
}

struct Shape {
  int N, nx, nu, facets;
  bool holdStages;  ///< input-free stages (nu = 0) between inputs, as input blocking makes them
  bool infeasible;
};

// A random stage QP around a random trajectory that satisfies the dynamics; every stage has
// `facets` random rows through or beyond that trajectory (30 % of them tight), stage 0 a box
// around its start, so the problem is feasible and bounded. `infeasible` adds a contradictory
// pair of rows at one stage.
OcpQp randomOcp(std::mt19937& rng, const Shape& sh) {
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(0, 1);
  auto randn = [&](Index r, Index c) { return MatrixXd(MatrixXd::NullaryExpr(r, c, [&] { return nd(rng); })); };
  OcpQp p;
  p.stages.resize(static_cast<size_t>(sh.N + 1));
  // stable dynamics (spectral radius 0.97), so that long horizons stay of moderate size
  const MatrixXd Qr = Eigen::HouseholderQR<MatrixXd>(randn(sh.nx, sh.nx)).householderQ();
  const MatrixXd A = 0.97 * Qr;
  const MatrixXd B = randn(sh.nx, sh.nu);
  VectorXd x = randn(sh.nx, 1);
  for (int i = 0; i <= sh.N; ++i) {
    OcpStage& s = p.stages[static_cast<size_t>(i)];
    const Index nu = (i == sh.N || (sh.holdStages && i % 3 != 0)) ? 0 : sh.nu;
    const MatrixXd L = randn(sh.nx + nu, sh.nx + nu);
    const MatrixXd H = L * L.transpose() / double(sh.nx + nu) + 0.1 * MatrixXd::Identity(sh.nx + nu, sh.nx + nu);
    s.Q = H.topLeftCorner(sh.nx, sh.nx);
    s.R = H.bottomRightCorner(nu, nu);
    s.S = H.bottomLeftCorner(nu, sh.nx);
    s.q = 3 * randn(sh.nx, 1);
    s.r = 3 * randn(nu, 1);
    const VectorXd u = randn(nu, 1);
    const Index nc = sh.facets + (i == 0 ? 2 * sh.nx : 0) + (sh.infeasible && i == sh.N / 2 ? 2 : 0);
    s.C = randn(nc, sh.nx);
    s.D = randn(nc, nu);
    s.d.resize(nc);
    // D u row by row (rows of an nc x 0 matrix are not formed: no input at this stage)
    const VectorXd Du = nu ? VectorXd(s.D * u) : VectorXd::Zero(nc);
    for (Index r = 0; r < sh.facets; ++r) s.d(r) = s.C.row(r).dot(x) + Du(r) + (ud(rng) < 0.3 ? 0.0 : ud(rng));
    Index r = sh.facets;
    if (i == 0)
      for (Index j = 0; j < sh.nx; ++j, r += 2) {
        s.C.row(r).setZero();
        s.C.row(r + 1).setZero();
        if (nu) s.D.middleRows(r, 2).setZero();
        s.C(r, j) = 1;
        s.C(r + 1, j) = -1;
        s.d(r) = x(j) + 1;
        s.d(r + 1) = 1 - x(j);
      }
    if (r < nc) {  // a'y <= b and a'y >= b + 1
      s.C.row(r + 1) = -s.C.row(r);
      if (nu) s.D.row(r + 1) = -s.D.row(r);
      s.d(r) = s.C.row(r).dot(x) + Du(r);
      s.d(r + 1) = -s.d(r) - 1.0;
    }
    if (i == sh.N) break;
    s.A = A;
    s.B = nu ? B : MatrixXd(sh.nx, 0);
    s.b = 0.1 * randn(sh.nx, 1);
    x = A * x + s.B * u + s.b;
  }
  return p;
}

// Largest scaled violation of the KKT conditions of a stage solution, computed stage by stage
// (independently of the solver's own residuals).
double stageKkt(const OcpQp& p, const solver::OcpQpSolution& s) {
  double res = 0.0;
  const size_t n = p.stages.size();
  for (size_t i = 0; i < n; ++i) {
    const OcpStage& g = p.stages[i];
    VectorXd rx = g.Q * s.x[i] + g.q - s.pi[i];
    VectorXd ru = g.R * s.u[i] + g.r;
    double scale = 1.0 + g.q.lpNorm<Eigen::Infinity>() + (g.Q * s.x[i]).lpNorm<Eigen::Infinity>();
    if (g.nu()) {
      rx += g.S.transpose() * s.u[i];
      ru += g.S * s.x[i];
    }
    if (g.nc()) {
      rx += g.C.transpose() * s.lambda[i];
      if (g.nu()) ru += g.D.transpose() * s.lambda[i];
      VectorXd lhs = g.C * s.x[i];
      if (g.nu()) lhs += g.D * s.u[i];
      const VectorXd slack = g.d - lhs;
      const double rowScale = 1.0 + g.d.lpNorm<Eigen::Infinity>();
      res = std::max(res, std::max(0.0, -slack.minCoeff()) / rowScale);
      res = std::max(res, std::max(0.0, -s.lambda[i].minCoeff()));
      res = std::max(res, slack.cwiseProduct(s.lambda[i]).cwiseAbs().maxCoeff() / (rowScale * (1.0 + s.lambda[i].lpNorm<Eigen::Infinity>())));
    }
    if (i + 1 < n) {
      rx += g.A.transpose() * s.pi[i + 1];
      if (g.nu()) ru += g.B.transpose() * s.pi[i + 1];
      VectorXd next = g.A * s.x[i] + g.b;
      if (g.nu()) next += g.B * s.u[i];
      res = std::max(res, (next - s.x[i + 1]).lpNorm<Eigen::Infinity>() / (1.0 + next.lpNorm<Eigen::Infinity>()));
    }
    res = std::max(res, rx.lpNorm<Eigen::Infinity>() / scale);
    if (g.nu()) res = std::max(res, ru.lpNorm<Eigen::Infinity>() / scale);
  }
  return res;
}
}  // namespace

TEST(SparseIpm, RandomStageQpsAgreeWithTheDenseSolverAndIpopt) {
  auto sparse = load("sparse-ipm");
  auto dense = load("dense-active-set");
  auto ipopt = load("ipopt", {{"tolerance", 1e-11}, {"max_iterations", 300}});
  std::mt19937 rng(7);
  const int trials = pcmpcTestCount(120, 12);
  double worstObj = 0, worstX = 0;
  int infeasibleSeen = 0, ipoptCompared = 0;
  for (int t = 0; t < trials; ++t) {
    if (std::getenv("TRACE_TRIAL") && std::atoi(std::getenv("TRACE_TRIAL")) == t) spdlog::set_level(spdlog::level::trace);
    else spdlog::set_level(spdlog::level::warn);
    const Shape sh{t % 4 == 0 ? 5 : (t % 4 == 1 ? 10 : 20), 2 + t % 4, 1 + t % 2, t % 3 == 0 ? 4 : (t % 3 == 1 ? 12 : 40),
                   t % 5 == 2, t % 8 == 7};
    const OcpQp p = randomOcp(rng, sh);
    const auto a = sparse->staged()->solve(p);
    const auto dp = solver::toDense(p);
    const auto b = dense->solve(dp);
    if (sh.infeasible) {
      EXPECT_EQ(a.status, QpStatus::Infeasible) << "trial " << t;
      EXPECT_EQ(b.status, QpStatus::Infeasible) << "trial " << t;
      ++infeasibleSeen;
      continue;
    }
    ASSERT_EQ(a.status, QpStatus::Optimal) << "trial " << t;
    ASSERT_EQ(b.status, QpStatus::Optimal) << "trial " << t;
    const VectorXd ya = solver::stack(p, a);
    const double dObj = std::abs(a.objective - b.objective) / (1.0 + std::abs(b.objective));
    const double dX = (ya - b.x).lpNorm<Eigen::Infinity>() / (1.0 + b.x.lpNorm<Eigen::Infinity>());
    worstObj = std::max(worstObj, dObj);
    worstX = std::max(worstX, dX);
    EXPECT_LT(dObj, 1e-6) << "trial " << t;
    EXPECT_LT(dX, 1e-6) << "trial " << t;
    EXPECT_LT(stageKkt(p, a), 1e-7) << "trial " << t;
    if (t % 4 == 0) {  // Ipopt, a third method, on a quarter of them
      const auto c = ipopt->solve(dp);
      ASSERT_EQ(c.status, QpStatus::Optimal) << "trial " << t;
      EXPECT_LT(std::abs(a.objective - c.objective) / (1.0 + std::abs(c.objective)), 1e-6) << "trial " << t;
      EXPECT_LT((ya - c.x).lpNorm<Eigen::Infinity>() / (1.0 + c.x.lpNorm<Eigen::Infinity>()), 1e-6) << "trial " << t;
      ++ipoptCompared;
    }
  }
  EXPECT_EQ(infeasibleSeen, trials / 8);
  EXPECT_GT(ipoptCompared, 0);
  std::printf("worst relative objective difference %.2e, worst solution difference %.2e\n", worstObj, worstX);
}

TEST(SparseIpm, LongHorizonsAndRichCorridorsMeetTheKktConditions) {
  // horizons up to 1000 and up to 200 facets per stage: too large to write densely
  auto sparse = load("sparse-ipm");
  std::mt19937 rng(11);
  const std::vector<Shape> shapes = {{100, 4, 2, 200, false, false}, {1000, 3, 1, 20, true, false},
                                     {1000, 4, 2, 4, false, false},  {400, 6, 2, 94, true, false},
                                     {1000, 3, 1, 20, false, true}};
  for (const Shape& sh : shapes) {
    spdlog::set_level(std::getenv("TRACE_TRIAL") && std::atoi(std::getenv("TRACE_TRIAL")) == sh.N * 1000 + sh.facets ? spdlog::level::trace : spdlog::level::warn);
    const OcpQp p = randomOcp(rng, sh);
    const auto a = sparse->staged()->solve(p);
    if (sh.infeasible) {
      EXPECT_EQ(a.status, QpStatus::Infeasible) << "N=" << sh.N;
      continue;
    }
    ASSERT_EQ(a.status, QpStatus::Optimal) << "N=" << sh.N << " facets " << sh.facets;
    EXPECT_LT(stageKkt(p, a), 1e-7) << "N=" << sh.N;
    EXPECT_LT(a.iterations, 60) << "N=" << sh.N;
  }
}

TEST(SparseIpm, DenseQpsWithEqualitiesAgreeWithTheActiveSetSolver) {
  auto sparse = load("sparse-ipm");
  auto dense = load("dense-active-set");
  std::mt19937 rng(5);
  for (int t = 0; t < 10; ++t) {
    const auto dp = solver::toDense(randomOcp(rng, {6, 3, 2, 8, t % 2 == 1, false}));
    const auto a = sparse->solve(dp);
    const auto b = dense->solve(dp);
    ASSERT_TRUE(a.ok() && b.ok()) << "trial " << t;
    EXPECT_LT((a.x - b.x).lpNorm<Eigen::Infinity>() / (1.0 + b.x.lpNorm<Eigen::Infinity>()), 1e-6);
    EXPECT_LT(solver::kktResidual(dp, a), 1e-7);
  }
  // equalities that fix every variable: nothing is left for the interior point
  solver::QpProblem fixed;
  fixed.H = MatrixXd::Identity(2, 2);
  fixed.g = VectorXd::Zero(2);
  fixed.Aeq = MatrixXd::Identity(2, 2);
  fixed.beq = (VectorXd(2) << 1, 2).finished();
  fixed.Ain = (MatrixXd(1, 2) << 1, 1).finished();
  fixed.bin = VectorXd::Constant(1, 5.0);
  const auto sf = sparse->solve(fixed);
  ASSERT_TRUE(sf.ok()) << solver::toString(sf.status);
  EXPECT_LT((sf.x - fixed.beq).norm(), 1e-12);
  // unconstrained: min |x|^2 - 2 x_1 + 4 x_2 at (1, -2)
  solver::QpProblem u;
  u.H = 2 * MatrixXd::Identity(2, 2);
  u.g = (VectorXd(2) << -2, 4).finished();
  const auto su = sparse->solve(u);
  ASSERT_TRUE(su.ok());
  EXPECT_LT((su.x - (VectorXd(2) << 1, -2).finished()).norm(), 1e-9);
}

TEST(SparseIpm, WarmStartFromTheSolutionAndIterationCap) {
  if (std::getenv("TRACE_TRIAL")) spdlog::set_level(spdlog::level::trace);
  auto sparse = load("sparse-ipm");
  std::mt19937 rng(3);
  const OcpQp p = randomOcp(rng, {50, 4, 2, 20, false, false});
  const auto cold = sparse->staged()->solve(p);
  ASSERT_TRUE(cold.ok());
  const solver::OcpWarmStart ws{cold.x, cold.u};
  const auto warm = sparse->staged()->solve(p, &ws);
  ASSERT_TRUE(warm.ok());
  EXPECT_LT((solver::stack(p, warm) - solver::stack(p, cold)).lpNorm<Eigen::Infinity>(), 1e-6);
  // the working set (screening) ends at the same point: the rows it leaves out all hold
  auto screened = load("sparse-ipm", {{"screening", true}});
  const OcpQp rich = randomOcp(rng, {60, 3, 1, 60, true, false});
  const auto full = sparse->staged()->solve(rich);
  ASSERT_TRUE(full.ok());
  const solver::OcpWarmStart near{full.x, full.u};
  const auto ws1 = screened->staged()->solve(rich, &near);
  ASSERT_TRUE(ws1.ok());
  EXPECT_LT((solver::stack(rich, ws1) - solver::stack(rich, full)).lpNorm<Eigen::Infinity>() /
                (1.0 + solver::stack(rich, full).lpNorm<Eigen::Infinity>()), 1e-6);
  EXPECT_LT(stageKkt(rich, ws1), 1e-7);
  solver::OcpWarmStart far = near;  // a poor predictor: the working set must grow
  for (auto& x : far.x) x.setZero();
  for (auto& u : far.u) u.setZero();
  const auto ws2 = screened->staged()->solve(rich, &far);
  ASSERT_TRUE(ws2.ok());
  EXPECT_LT(stageKkt(rich, ws2), 1e-7);
  auto capped = load("sparse-ipm", {{"max_iterations", 2}});
  EXPECT_EQ(capped->staged()->solve(p).status, QpStatus::IterationLimit);
}

TEST(SparseIpm, MisShapedStagesAreNamed) {
  std::mt19937 rng(1);
  OcpQp p = randomOcp(rng, {4, 2, 1, 4, false, false});
  p.stages[2].A = MatrixXd::Identity(3, 3);
  try {
    load("sparse-ipm")->staged()->solve(p);
    FAIL() << "no error";
  } catch (const ShapeError& e) {
    EXPECT_NE(std::string(e.what()).find("stage 2: A"), std::string::npos) << e.what();
  }
}
