#include "tube/model_error.hpp"

#include <functional>
#include <random>

#include "util/error.hpp"

namespace pcmpc::tube {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// Calls visit(x, u) at the corners of the box (all 2^(n+m) up to n + m = 12, else 4096 drawn at
// random) and at o.samples uniform points.
void sampleBox(const VectorXd& xLo, const VectorXd& xHi, const VectorXd& uLo, const VectorXd& uHi, const SamplingOptions& o,
               const std::function<void(const VectorXd&, const VectorXd&)>& visit) {
  const Index n = xLo.size(), m = uLo.size(), d = n + m;
  VectorXd lo(d), hi(d);
  lo << xLo, uLo;
  hi << xHi, uHi;
  if (!lo.allFinite() || !hi.allFinite())
    throw Error("model-error sampling: the state and input boxes must be bounded (got [" + std::to_string(lo.minCoeff()) + ", " +
                std::to_string(hi.maxCoeff()) + "])");
  VectorXd p(d);
  std::mt19937_64 g(o.seed);
  if (d <= 12) {
    for (long c = 0; c < (1L << d); ++c) {
      for (Index i = 0; i < d; ++i) p(i) = (c >> i) & 1 ? hi(i) : lo(i);
      visit(p.head(n), p.tail(m));
    }
  } else {  // 4096 corners drawn at random
    for (int c = 0; c < 4096; ++c) {
      for (Index i = 0; i < d; ++i) p(i) = (g() & 1) ? hi(i) : lo(i);
      visit(p.head(n), p.tail(m));
    }
  }
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int s = 0; s < o.samples; ++s) {
    for (Index i = 0; i < d; ++i) p(i) = lo(i) + U(g) * (hi(i) - lo(i));
    visit(p.head(n), p.tail(m));
  }
}

}  // namespace

MatrixXd jacobianDeviationBound(const model::Model& f, const MatrixXd& A, const MatrixXd& B, const VectorXd& xLo, const VectorXd& xHi,
                                const VectorXd& uLo, const VectorXd& uHi, const SamplingOptions& o) {
  const Index n = A.rows(), m = B.cols();
  MatrixXd M = MatrixXd::Zero(n, n + m);
  auto data = f.createData();
  sampleBox(xLo, xHi, uLo, uHi, o, [&](const VectorXd& x, const VectorXd& u) {
    f.calcDiff(*data, x, u);
    M.leftCols(n) = M.leftCols(n).cwiseMax((data->Fx - A).cwiseAbs());
    M.rightCols(m) = M.rightCols(m).cwiseMax((data->Fu - B).cwiseAbs());
  });
  return M;
}

VectorXd modelDifferenceBound(const model::Model& f, const model::Model& g, const VectorXd& xLo, const VectorXd& xHi, const VectorXd& uLo,
                              const VectorXd& uHi, const SamplingOptions& o) {
  auto df = f.createData(), dg = g.createData();
  VectorXd e = VectorXd::Zero(f.nx());
  sampleBox(xLo, xHi, uLo, uHi, o, [&](const VectorXd& x, const VectorXd& u) {
    f.calc(*df, x, u);
    g.calc(*dg, x, u);
    e = e.cwiseMax((df->xnext - dg->xnext).cwiseAbs());
  });
  return e;
}

}  // namespace pcmpc::tube
