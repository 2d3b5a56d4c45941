// Google Benchmark: time per solve of the QP plugins on case study 1's Parent QP
// (N = 120, blocking 4: 30 inputs + z_0 = 32 variables, ~540 inequality rows).
#include <benchmark/benchmark.h>

#include <Eigen/Dense>

#include "control/condensing.hpp"
#include "plugin/registry.hpp"
#include "solver/qp.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;

namespace {
solver::QpProblem parentQp() {
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  const int N = 120;
  const auto pred = control::condense(A, B, control::blockPattern(N, 4));
  const int nb = pred.numBlocks, nc = 2 + nb;
  const VectorXd x0 = (VectorXd(2) << 2700, 0).finished(), r = (VectorXd(2) << 40, 0).finished();
  MatrixXd T(2 * (N + 1), nc);
  T << pred.Phi, pred.Gamma;
  solver::QpProblem p;
  p.H = MatrixXd::Zero(nc, nc);
  p.g = VectorXd::Zero(nc);
  for (int i = 0; i <= N; ++i) {
    const auto Ti = T.middleRows(2 * i, 2);
    p.H += 2 * Ti.transpose() * Ti;
    p.g -= 2 * Ti.transpose() * r;
  }
  p.H.bottomRightCorner(nb, nb) += 2 * 4 * MatrixXd::Identity(nb, nb);  // R = 1 on each held input
  std::vector<std::pair<Eigen::RowVectorXd, double>> rows;
  for (int i = 1; i <= N; ++i) {
    const auto Ti = T.middleRows(2 * i, 2);
    rows.emplace_back(-Ti.row(0), -35.9);
    rows.emplace_back(Ti.row(0), 9914.1);
    rows.emplace_back(Ti.row(1), 9984.9);
    rows.emplace_back(-Ti.row(1), 9984.9);
  }
  for (int b = 0; b < nb; ++b) {
    rows.emplace_back(Eigen::RowVectorXd::Unit(nc, 2 + b), 2.046);
    rows.emplace_back(-Eigen::RowVectorXd::Unit(nc, 2 + b), 2.046);
  }
  for (int j = 0; j < 2; ++j) {  // x0 in z_0 (+) box(76.77, 11.55)
    const double hw = j == 0 ? 76.77 : 11.55;
    rows.emplace_back(Eigen::RowVectorXd::Unit(nc, j), x0(j) + hw);
    rows.emplace_back(-Eigen::RowVectorXd::Unit(nc, j), -x0(j) + hw);
  }
  // terminal box around the target
  const auto TN = T.middleRows(2 * N, 2);
  rows.emplace_back(TN.row(0), 40 + 60);
  rows.emplace_back(-TN.row(0), -(40 - 60));
  rows.emplace_back(TN.row(1), 3);
  rows.emplace_back(-TN.row(1), 3);
  p.Ain.resize(static_cast<int>(rows.size()), nc);
  p.bin.resize(static_cast<int>(rows.size()));
  for (size_t i = 0; i < rows.size(); ++i) {
    p.Ain.row(static_cast<int>(i)) = rows[i].first;
    p.bin(static_cast<int>(i)) = rows[i].second;
  }
  return p;
}

void run(benchmark::State& state, const std::string& name, bool warm) {
  const solver::QpProblem p = parentQp();
  plugin::Registry reg;
  auto qp = reg.create<solver::QpSolver>(name, nlohmann::json::object());
  const auto first = qp->solve(p);
  if (!first.ok()) state.SkipWithError(("QP not solved: " + std::string(solver::toString(first.status))).c_str());
  solver::QpWarmStart ws{first.activeSet};
  int iters = 0;
  for (auto _ : state) {
    const auto s = qp->solve(p, warm ? &ws : nullptr);
    iters = s.iterations;
    benchmark::DoNotOptimize(s.x.data());
  }
  state.counters["variables"] = static_cast<double>(p.H.rows());
  state.counters["constraints"] = static_cast<double>(p.Ain.rows());
  state.counters["iterations"] = iters;
}
}  // namespace

BENCHMARK_CAPTURE(run, dense_active_set_cold, std::string("dense-active-set"), false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, dense_active_set_warm, std::string("dense-active-set"), true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, ipopt, std::string("ipopt"), false)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
