// Unit: the two qp_solver plugins (dense-active-set, ipopt), loaded through the registry.
#include <gtest/gtest.h>

#include "test_config.hpp"

#include <Eigen/Dense>
#include <random>

#include "control/condensing.hpp"
#include "plugin/registry.hpp"
#include "random_qp.hpp"
#include "solver/qp.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;
using solver::QpProblem;
using solver::QpStatus;

namespace {
std::shared_ptr<solver::QpSolver> load(const std::string& name, nlohmann::json opts = nlohmann::json::object()) {
  return plugin::Registry().create<solver::QpSolver>(name, opts);
}

using pcmpc::testing::randomQp;
}  // namespace

TEST(QpSolvers, FiveHundredRandomQpsAgreeWithIpopt) {
  auto fast = load("dense-active-set");
  auto ref = load("ipopt", {{"tolerance", 1e-11}, {"max_iterations", 200}});
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> dn(2, 60);
  int infeasibleSeen = 0;
  double worstObj = 0, worstX = 0;
  const int trials = pcmpcTestCount(500, 50);
  for (int trial = 0; trial < trials; ++trial) {
    const int n = trial < 10 ? 150 : dn(rng);  // ten at the full size, the rest smaller (Ipopt is slow)
    const int m = std::min(600, 4 * n);
    const int meq = trial % 3 == 0 ? n / 4 : 0;
    const bool infeasible = trial % 10 == 9;
    const QpProblem p = randomQp(rng, n, m, meq, infeasible);
    const auto a = fast->solve(p);
    const auto b = ref->solve(p);
    if (infeasible) {
      EXPECT_EQ(a.status, QpStatus::Infeasible) << "trial " << trial;
      EXPECT_NE(b.status, QpStatus::Optimal) << "trial " << trial;
      ++infeasibleSeen;
      continue;
    }
    ASSERT_EQ(a.status, QpStatus::Optimal) << "trial " << trial << " n=" << n;
    ASSERT_EQ(b.status, QpStatus::Optimal) << "trial " << trial << " n=" << n;
    const double dObj = std::abs(a.objective - b.objective) / (1.0 + std::abs(b.objective));
    const double dX = (a.x - b.x).lpNorm<Eigen::Infinity>() / (1.0 + b.x.lpNorm<Eigen::Infinity>());
    worstObj = std::max(worstObj, dObj);
    worstX = std::max(worstX, dX);
    EXPECT_LT(dObj, 1e-6) << "trial " << trial;
    EXPECT_LT(dX, 1e-6) << "trial " << trial;
    EXPECT_LT(solver::kktResidual(p, a), 1e-7) << "trial " << trial;
  }
  EXPECT_EQ(infeasibleSeen, trials / 10);
  std::printf("worst relative objective difference %.2e, worst solution difference %.2e\n", worstObj, worstX);
}

TEST(QpSolvers, WarmStartGivesTheSameAnswerInFewerIterations) {
  auto fast = load("dense-active-set");
  std::mt19937 rng(9);
  std::normal_distribution<double> nd;
  int coldTotal = 0, warmTotal = 0;
  for (int trial = 0; trial < 50; ++trial) {
    QpProblem p = randomQp(rng, 40, 160, 0, false);
    const auto first = fast->solve(p);
    ASSERT_TRUE(first.ok());
    p.g += 0.01 * VectorXd::NullaryExpr(40, [&] { return nd(rng); });  // the next MPC step's problem
    const auto cold = fast->solve(p);
    solver::QpWarmStart w{first.activeSet};
    const auto warm = fast->solve(p, &w);
    ASSERT_TRUE(cold.ok() && warm.ok());
    EXPECT_LT((cold.x - warm.x).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LE(warm.iterations, cold.iterations);
    coldTotal += cold.iterations;
    warmTotal += warm.iterations;
  }
  EXPECT_LT(warmTotal, coldTotal / 2);
}

// prepare(H) factorises ahead (DESIGN section 8): the solves that follow, with that Hessian and
// with others beyond the kept ones, give bit for bit what a solver without it gives; a Hessian that
// is not positive definite is left to the solve, which reports it.
TEST(QpSolvers, PreparedHessiansGiveTheSameAnswers) {
  auto prepared = load("dense-active-set"), plain = load("dense-active-set");
  std::mt19937 rng(21);
  std::vector<QpProblem> ps;
  for (int i = 0; i < 12; ++i) ps.push_back(randomQp(rng, 20 + i, 80, i % 3, false));
  for (const auto& p : ps) prepared->prepare(p.H);  // more than the 8 kept: the first ones are dropped
  EXPECT_EQ(prepared->factorizations(), 12);
  // the 8 kept ones (the last prepared) are solved without a factorisation; each of the 4 dropped
  // ones is factorised again by its solve
  for (size_t i = ps.size(); i-- > 0;) {
    const long before = prepared->factorizations();
    const auto a = prepared->solve(ps[i]), b = plain->solve(ps[i]);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(prepared->factorizations() - before, i >= 4 ? 0 : 1) << "problem " << i;
  }
  EXPECT_EQ(plain->factorizations(), 12);  // one per distinct Hessian
  for (const auto& p : ps) (void)plain->solve(p);
  EXPECT_EQ(plain->factorizations(), 16);  // its 8 kept are ps[0..7], the last solved: only ps[8..11] are new
  QpProblem bad = ps.front();
  bad.H(0, 0) = -1.0;
  prepared->prepare(bad.H);
  EXPECT_EQ(prepared->solve(bad).status, solver::QpStatus::NumericalFailure);
}

// QpProblem::matricesId (DESIGN section 8): a caller that keeps H and the rows fixed and changes
// only g and the right-hand sides says so, and the solver keeps the rows' norms between solves.
// The answers are bit for bit those of a solver told nothing, also with trailing zero rows whose
// right-hand side turns negative (no longer padding: the problem is infeasible).
TEST(QpSolvers, ProblemsWithKnownMatricesGiveTheSameAnswers) {
  auto known = load("dense-active-set"), plain = load("dense-active-set");
  std::mt19937 rng(5);
  std::normal_distribution<double> nd;
  for (int set = 0; set < 3; ++set) {
    QpProblem p = randomQp(rng, 12 + 5 * set, 60, set % 2, false);
    p.Ain.conservativeResize(p.Ain.rows() + 4, Eigen::NoChange);  // 4 trailing zero rows
    p.Ain.bottomRows(4).setZero();
    p.bin.conservativeResize(p.bin.size() + 4);
    p.bin.tail(4).setOnes();
    const VectorXd b0 = p.bin, g0 = p.g;
    for (int step = 0; step < 6; ++step) {
      p.g = g0 + VectorXd::NullaryExpr(g0.size(), [&] { return nd(rng); });
      p.bin.head(b0.size() - 4) = b0.head(b0.size() - 4) + 0.2 * VectorXd::NullaryExpr(b0.size() - 4, [&] { return std::abs(nd(rng)); });
      if (step == 5) p.bin(p.bin.size() - 2) = -1.0;  // 0 x <= -1
      QpProblem q = p;
      q.matricesId = 100 + static_cast<std::uint64_t>(set);
      const auto a = known->solve(q), b = plain->solve(p);
      ASSERT_EQ(a.status, b.status) << "set " << set << ", step " << step;
      if (step == 5) {
        EXPECT_EQ(a.status, QpStatus::Infeasible);
        continue;
      }
      ASSERT_TRUE(a.ok());
      EXPECT_EQ(a.x, b.x) << "set " << set << ", step " << step;
      EXPECT_EQ(a.activeSet, b.activeSet);
    }
  }
  EXPECT_EQ(known->factorizations(), 3);  // one per Hessian
}

namespace {
// Ain x as the dense product plus an error in one row (0: none), counting its calls
struct CountingProduct final : solver::RowProduct {
  const MatrixXd* Ain = nullptr;
  double error = 0.0;
  int calls = 0;
  void multiply(const Eigen::Ref<const VectorXd>& x, Eigen::Ref<VectorXd> out) override {
    ++calls;
    out.noalias() = *Ain * x;
    out(out.size() / 2) += error;
  }
};
}  // namespace

TEST(QpSolvers, ARowProductIsUsedForTheSlacksAndOneThatDisagreesWithAinIsRefused) {
  auto withProduct = load("dense-active-set"), plain = load("dense-active-set");
  std::mt19937 rng(11);
  QpProblem p = randomQp(rng, 15, 70, 0, false);
  CountingProduct prod;
  prod.Ain = &p.Ain;
  QpProblem q = p;
  q.matricesId = 7;
  q.rowProduct = &prod;
  withProduct->prepare(q);  // checks the product against Ain
  const int afterPrepare = prod.calls;
  const auto a = withProduct->solve(q), b = plain->solve(p);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_GT(prod.calls, afterPrepare) << "the solver takes its slacks from the caller's product";
  EXPECT_LE((a.x - b.x).lpNorm<Eigen::Infinity>(), 1e-9 * (1.0 + b.x.lpNorm<Eigen::Infinity>()));
  EXPECT_EQ(a.activeSet, b.activeSet);
  ASSERT_FALSE(a.activeSet.empty());
  // its output is what the solver works with: once checked, a product that makes an active row look
  // satisfied with room to spare gives another answer
  prod.error = 0.0;
  struct Shifted final : solver::RowProduct {
    CountingProduct* base;
    int row;
    void multiply(const Eigen::Ref<const VectorXd>& x, Eigen::Ref<VectorXd> out) override {
      base->multiply(x, out);
      out(row) -= 1e3;
    }
  } shifted;
  shifted.base = &prod;
  shifted.row = a.activeSet.front();
  q.rowProduct = &shifted;  // (same id: prepared and checked above with the true product)
  const auto c = withProduct->solve(q);
  EXPECT_TRUE(!c.ok() || (c.x - b.x).lpNorm<Eigen::Infinity>() > 1e-6) << "the product's values are not used";

  CountingProduct wrong;
  wrong.Ain = &p.Ain;
  wrong.error = 1e-3;
  QpProblem w = p;
  w.matricesId = 8;
  w.rowProduct = &wrong;
  try {
    withProduct->prepare(w);
    FAIL() << "a row product that disagrees with Ain was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("row product"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("row 35"), std::string::npos) << e.what();
  }
}

TEST(QpSolvers, BadlyScaledCondensedMpcQpOfCaseStudy1) {
  // states ~1e3, objective ~1e8, inputs of a few units, terminal equality z_N = 0. From 2700 the
  // problem is infeasible (2 sqrt(2700 / 2.86) = 61.5 > 60 steps), from 2000 it is feasible.
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  const int N = 60;
  const auto pred = control::condense(A, B, control::blockPattern(N, 1));
  for (const double start : {2000.0, 2700.0}) {
  const VectorXd x0 = (VectorXd(2) << start, 0).finished();
  const MatrixXd Qbar = MatrixXd::Identity(2 * (N + 1), 2 * (N + 1));
  QpProblem p;
  p.H = 2 * (pred.Gamma.transpose() * Qbar * pred.Gamma + MatrixXd::Identity(N, N));
  p.g = 2 * pred.Gamma.transpose() * Qbar * pred.Phi * x0;
  // -40.77 <= z1, |z2| <= 9996, |v| <= 2.86, z_N = 0
  std::vector<std::pair<VectorXd, double>> rows;
  for (int i = 1; i <= N; ++i) {
    const MatrixXd G = pred.Gamma.middleRows(2 * i, 2);
    const VectorXd f = pred.Phi.middleRows(2 * i, 2) * x0;
    rows.emplace_back(-G.row(0).transpose(), 40.77 + f(0));
    rows.emplace_back(G.row(1).transpose(), 9996 - f(1));
    rows.emplace_back(-G.row(1).transpose(), 9996 + f(1));
  }
  for (int j = 0; j < N; ++j) {
    rows.emplace_back(VectorXd::Unit(N, j), 2.86);
    rows.emplace_back(-VectorXd::Unit(N, j), 2.86);
  }
  p.Ain.resize(static_cast<int>(rows.size()), N);
  p.bin.resize(static_cast<int>(rows.size()));
  for (size_t r = 0; r < rows.size(); ++r) {
    p.Ain.row(static_cast<int>(r)) = rows[r].first.transpose();
    p.bin(static_cast<int>(r)) = rows[r].second;
  }
  p.Aeq = pred.Gamma.bottomRows(2);
  p.beq = -pred.Phi.bottomRows(2) * x0;
  const auto a = load("dense-active-set")->solve(p);
  const auto b = load("ipopt", {{"tolerance", 1e-12}})->solve(p);
  if (start > 2500) {
    EXPECT_EQ(a.status, QpStatus::Infeasible);
    EXPECT_NE(b.status, QpStatus::Optimal);
    continue;
  }
  ASSERT_EQ(a.status, QpStatus::Optimal);
  ASSERT_EQ(b.status, QpStatus::Optimal);
  EXPECT_LT(std::abs(a.objective - b.objective) / std::abs(b.objective), 1e-6);
  EXPECT_LT((a.x - b.x).lpNorm<Eigen::Infinity>(), 1e-4);
  EXPECT_LT(solver::kktResidual(p, a), 1e-7);
  }
}

TEST(QpSolvers, EqualityOnlyAndUnconstrainedProblems) {
  auto fast = load("dense-active-set");
  QpProblem p;
  p.H = MatrixXd::Identity(3, 3);
  p.g = VectorXd::Zero(3);
  p.Aeq = (MatrixXd(1, 3) << 1, 1, 1).finished();
  p.beq = VectorXd::Constant(1, 3.0);
  const auto s = fast->solve(p);
  ASSERT_TRUE(s.ok());
  EXPECT_LT((s.x - VectorXd::Ones(3)).norm(), 1e-12);  // projection of 0 onto x1+x2+x3 = 3
  EXPECT_NEAR(s.lambdaEq(0), -1.0, 1e-12);
  QpProblem u;
  u.H = 2 * MatrixXd::Identity(2, 2);
  u.g = (VectorXd(2) << -2, 4).finished();
  const auto su = fast->solve(u);
  EXPECT_LT((su.x - (VectorXd(2) << 1, -2).finished()).norm(), 1e-12);
  EXPECT_THROW(fast->solve(QpProblem{MatrixXd::Identity(2, 2), VectorXd::Zero(3), {}, {}, {}, {}}), pcmpc::ShapeError);
}

TEST(QpSolvers, IterationCapIsReported) {
  auto capped = load("dense-active-set", {{"max_iterations", 2}});
  std::mt19937 rng(3);
  const auto s = capped->solve(randomQp(rng, 30, 120, 0, false));
  EXPECT_EQ(s.status, QpStatus::IterationLimit);
}
