// Unit: plugins/qp-dense-active-set (goldfarb_idnani) -- the hot start: a warm start that begins
// from the last face of the problem with the same matricesId (its J, R and active rows) instead
// of factorising every warm row again. Each answer is compared with the same solve from scratch
// (a solver told no matricesId, which keeps no face) and checked by solver::kktResidual.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <random>

#include "goldfarb_idnani.hpp"
#include "random_qp.hpp"
#include "solver/qp.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;
using solver::QpProblem;

namespace {
plugins::GoldfarbIdnaniOptions options() {
  plugins::GoldfarbIdnaniOptions o;
  o.maxIterations = 2000;
  o.tolerance = 1e-11;
  o.timeLimit = 0;
  o.kktTolerance = 1e-6;
  return o;
}

using pcmpc::testing::randomQp;

// a warm start as a caller makes one: the last active rows, some dropped, some added, a repeated
// one, indices out of range, now and then none at all
solver::QpWarmStart edited(const std::vector<int>& last, int m, std::mt19937& rng, double emptyShare, bool& empty) {
  std::uniform_real_distribution<double> ud(0, 1);
  std::uniform_int_distribution<int> row(0, m - 1);
  solver::QpWarmStart w;
  empty = ud(rng) < emptyShare;
  if (empty) return w;
  w.activeSet = last;
  if (!w.activeSet.empty() && ud(rng) < 0.4) w.activeSet.erase(w.activeSet.begin() + row(rng) % w.activeSet.size());
  if (ud(rng) < 0.4) w.activeSet.insert(w.activeSet.begin() + row(rng) % (w.activeSet.size() + 1), row(rng));
  if (!w.activeSet.empty() && ud(rng) < 0.1) w.activeSet.push_back(w.activeSet.front());
  if (ud(rng) < 0.05) {
    w.activeSet.push_back(-1);
    w.activeSet.push_back(m + 5);
  }
  if (w.activeSet.empty()) w.activeSet.push_back(row(rng));
  return w;
}

struct Compared {
  long nonEmptyWarm = 0, activeRowsSeen = 0;
};

// one step of a sequence: perturb g and bin, solve hot and from scratch, compare
void step(QpProblem& keyed, QpProblem& plain, const QpProblem& base, plugins::GoldfarbIdnani& hot, plugins::GoldfarbIdnani& cold,
          std::vector<int>& last, std::mt19937& rng, Compared& c, int k, double emptyShare = 0.05) {
  std::normal_distribution<double> nd;
  keyed.g = base.g + 0.5 * std::sin(0.1 * k) * VectorXd::NullaryExpr(base.g.size(), [&] { return nd(rng); });
  keyed.bin = base.bin + 0.05 * VectorXd::NullaryExpr(base.bin.size(), [&] { return std::abs(nd(rng)); });
  plain.g = keyed.g;
  plain.bin = keyed.bin;
  bool empty = false;
  const solver::QpWarmStart w = edited(last, static_cast<int>(base.bin.size()), rng, emptyShare, empty);
  c.nonEmptyWarm += empty ? 0 : 1;
  solver::QpSolution a, b;
  hot.solveInto(keyed, &w, a);
  cold.solveInto(plain, &w, b);
  ASSERT_TRUE(a.ok()) << "step " << k;
  ASSERT_TRUE(b.ok()) << "step " << k;
  EXPECT_LE((a.x - b.x).lpNorm<Eigen::Infinity>(), 1e-9 * (1.0 + b.x.lpNorm<Eigen::Infinity>())) << "step " << k;
  EXPECT_NEAR(a.objective, b.objective, 1e-9 * (1.0 + std::abs(b.objective))) << "step " << k;
  EXPECT_LT(solver::kktResidual(keyed, a), 1e-8) << "step " << k;
  std::vector<int> sa = a.activeSet, sb = b.activeSet;
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  EXPECT_EQ(sa, sb) << "step " << k;
  c.activeRowsSeen += static_cast<long>(a.activeSet.size());
  last = a.activeSet;
}
}  // namespace

TEST(HotStart, ThreeHundredFiftyHotStartsGiveTheAnswersOfSolvesFromScratch) {
  std::mt19937 rng(3);
  const QpProblem base = randomQp(rng, 20, 90);
  QpProblem keyed = base, plain = base;
  keyed.matricesId = 9;  // hot: H and Ain never change
  plugins::GoldfarbIdnani hot(options()), cold(options());
  hot.prepare(keyed);
  std::vector<int> last;
  Compared c;
  const int steps = 350;
  for (int k = 0; k < steps; ++k) {
    step(keyed, plain, base, hot, cold, last, rng, c, k, 0.0);  // (always a warm start: an empty one begins from L^{-T})
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_GT(c.activeRowsSeen, 5L * steps) << "the sequence has few active rows: it tests little";
  EXPECT_EQ(cold.hotStarts(), 0) << "a problem without a matricesId keeps no face";
  // every warm start but the first is hot, except one in every 101: after 100 hot starts in a row
  // the face is rebuilt from L^{-T}, so that round-off in its updates does not accumulate
  EXPECT_EQ(hot.hotStarts(), (steps - 1) - (steps - 1) / 101);
  EXPECT_EQ(hot.hotRetries(), 0) << "a hot start needed the solve from scratch (its answer was not the optimum)";
  std::printf("%ld hot starts of %ld warm starts, %.1f active rows on average\n", hot.hotStarts(), c.nonEmptyWarm,
              static_cast<double>(c.activeRowsSeen) / steps);
}

TEST(HotStart, EachProblemIdKeepsItsOwnFace) {
  // two problems of different sizes taking turns on one solver (a Parent's blocking phases do)
  std::mt19937 rng(5);
  const QpProblem baseA = randomQp(rng, 12, 50), baseB = randomQp(rng, 17, 70);
  QpProblem keyedA = baseA, plainA = baseA, keyedB = baseB, plainB = baseB;
  keyedA.matricesId = 21;
  keyedB.matricesId = 22;
  plugins::GoldfarbIdnani hot(options()), cold(options());
  std::vector<int> lastA, lastB;
  Compared c;
  for (int k = 0; k < 120; ++k) {
    if (k % 2 == 0)
      step(keyedA, plainA, baseA, hot, cold, lastA, rng, c, k);
    else
      step(keyedB, plainB, baseB, hot, cold, lastB, rng, c, k);
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_GE(hot.hotStarts(), c.nonEmptyWarm - 20) << "a problem's face is lost when another problem is solved";
}

TEST(HotStart, ASolverThatKeepsNoFactorisationKeepsNoFace) {
  // keptFactorizations = 0 (the SQP's solver: its Hessian changes every iteration)
  std::mt19937 rng(8);
  const QpProblem base = randomQp(rng, 10, 40);
  QpProblem keyed = base, plain = base;
  keyed.matricesId = 31;
  plugins::GoldfarbIdnaniOptions o = options();
  o.keptFactorizations = 0;
  plugins::GoldfarbIdnani hot(o), cold(options());
  std::vector<int> last;
  Compared c;
  for (int k = 0; k < 30; ++k) {
    step(keyed, plain, base, hot, cold, last, rng, c, k);
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_EQ(hot.hotStarts(), 0);
}

TEST(HotStart, MoreProblemsThanKeptFacesTakeTurnsAndStayRight) {
  // ten ids on a solver that keeps eight: the oldest face's buffers go to the newest id
  std::mt19937 rng(13);
  std::vector<QpProblem> base, keyed, plain;
  for (int i = 0; i < 10; ++i) {
    base.push_back(randomQp(rng, 8 + i, 30 + 3 * i));
    keyed.push_back(base.back());
    keyed.back().matricesId = 100 + static_cast<std::uint64_t>(i);
    plain.push_back(base.back());
  }
  plugins::GoldfarbIdnani hot(options()), cold(options());
  std::vector<std::vector<int>> last(10);
  Compared c;
  for (int k = 0; k < 200; ++k) {
    const size_t i = static_cast<size_t>(k < 100 ? k % 10 : k % 3);  // all ten in turn, then three
    step(keyed[i], plain[i], base[i], hot, cold, last[i], rng, c, k);
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_GE(hot.hotStarts(), 90) << "the three problems of the second half keep their faces";
}

TEST(HotStart, AfterResetTheAnswersAreANewSolversToTheLastBit) {
  // a controller's reset: what ran before it leaves no trace in the answers (a Monte Carlo replay
  // equals the campaign's run)
  std::mt19937 rng(17);
  const QpProblem base = randomQp(rng, 16, 70);
  QpProblem keyed = base, plain = base;
  keyed.matricesId = 41;
  plugins::GoldfarbIdnani used(options()), reference(options()), cold(options());
  std::vector<int> last;
  Compared c;
  for (int k = 0; k < 40; ++k) step(keyed, plain, base, used, cold, last, rng, c, k);  // some history
  used.reset();
  // the same sequence of problems and warm starts for both
  std::mt19937 seq(23);
  std::normal_distribution<double> nd;
  std::vector<int> lastUsed = last, lastRef = last;  // a first warm start that names rows (a face from before the reset would apply)
  for (int k = 0; k < 40; ++k) {
    keyed.g = base.g + 0.5 * VectorXd::NullaryExpr(base.g.size(), [&] { return nd(seq); });
    keyed.bin = base.bin + 0.05 * VectorXd::NullaryExpr(base.bin.size(), [&] { return std::abs(nd(seq)); });
    solver::QpWarmStart wu, wr;
    wu.activeSet = lastUsed;
    wr.activeSet = lastRef;
    solver::QpSolution a, b;
    used.solveInto(keyed, &wu, a);
    reference.solveInto(keyed, &wr, b);
    ASSERT_TRUE(a.ok() && b.ok()) << "step " << k;
    ASSERT_EQ(a.activeSet, b.activeSet) << "step " << k;
    for (Eigen::Index i = 0; i < a.x.size(); ++i) ASSERT_EQ(a.x(i), b.x(i)) << "step " << k << ", entry " << i;
    lastUsed = a.activeSet;
    lastRef = b.activeSet;
  }
  EXPECT_GT(used.hotStarts(), 70) << "the sequence after the reset is hot too";
}

TEST(HotStart, AProblemWithEqualitiesIsWarmStartedAsBefore) {
  // equality rows are added first, by primal steps: such a problem keeps no face
  std::mt19937 rng(19);
  QpProblem base = randomQp(rng, 14, 50);
  std::normal_distribution<double> nd;
  plugins::GoldfarbIdnani ref0(options());
  const auto free = ref0.solve(base, nullptr);
  ASSERT_TRUE(free.ok());
  base.Aeq = MatrixXd::NullaryExpr(3, 14, [&] { return nd(rng); });
  base.beq = base.Aeq * free.x;  // (feasible together with the rows: free.x satisfies them)
  QpProblem keyed = base, plain = base;
  keyed.matricesId = 51;
  plugins::GoldfarbIdnani hot(options()), cold(options());
  std::vector<int> last;
  Compared c;
  for (int k = 0; k < 30; ++k) {
    keyed.beq = base.beq;
    plain.beq = base.beq;
    step(keyed, plain, base, hot, cold, last, rng, c, k);
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_EQ(hot.hotStarts(), 0);
}
