#include "model/model.hpp"

#include <cmath>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::model {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

const char* toString(JacobianKind k) {
  switch (k) {
    case JacobianKind::Analytic: return "analytic";
    case JacobianKind::AutoDiff: return "automatic (Eigen AutoDiff)";
    case JacobianKind::FiniteDifference: return "finite differences";
  }
  return "?";
}

void Model::finiteDifferences(ModelData& d, const VectorXd& x, const VectorXd& u) const {
  // Central differences with step sqrt-of-cube-root-eps scaled to the variable.
  calc(d, x, u);
  d.ftmp = d.xnext;
  d.xtmp = x;
  d.utmp = u;
  for (Index j = 0; j < nx(); ++j) {
    const double h = 6e-6 * std::max(1.0, std::abs(x(j)));
    d.xtmp(j) = x(j) + h;
    calc(d, d.xtmp, u);
    d.Fx.col(j) = d.xnext;
    d.xtmp(j) = x(j) - h;
    calc(d, d.xtmp, u);
    d.Fx.col(j) = (d.Fx.col(j) - d.xnext) / (2 * h);
    d.xtmp(j) = x(j);
  }
  for (Index j = 0; j < nu(); ++j) {
    const double h = 6e-6 * std::max(1.0, std::abs(u(j)));
    d.utmp(j) = u(j) + h;
    calc(d, x, d.utmp);
    d.Fu.col(j) = d.xnext;
    d.utmp(j) = u(j) - h;
    calc(d, x, d.utmp);
    d.Fu.col(j) = (d.Fu.col(j) - d.xnext) / (2 * h);
    d.utmp(j) = u(j);
  }
  d.xnext = d.ftmp;
}

void Model::calcDiff(ModelData& d, const VectorXd& x, const VectorXd& u) const { finiteDifferences(d, x, u); }

VectorXd Model::step(const VectorXd& x, const VectorXd& u) const {
  auto d = createData();
  calc(*d, x, u);
  return d->xnext;
}

std::pair<MatrixXd, MatrixXd> Model::linearize(const VectorXd& x, const VectorXd& u) const {
  auto d = createData();
  calcDiff(*d, x, u);
  return {d->Fx, d->Fu};
}

NonlinearityBound estimateNonlinearity(const Model& m, const MatrixXd& A, const VectorXd& lower, const VectorXd& upper,
                                       int samplesPerAxis) {
  const Index n = m.nx();
  requireShape(A, n, n, "estimateNonlinearity: A");
  requireSize(lower, n, "estimateNonlinearity: lower");
  requireSize(upper, n, "estimateNonlinearity: upper");
  auto d = m.createData();
  const VectorXd u0 = VectorXd::Zero(m.nu());
  // grid for n <= 3, deterministic pseudo-random samples above
  long total = 1;
  for (Index i = 0; i < n && total < 200000; ++i) total *= samplesPerAxis;
  if (n > 3) total = 20000;
  std::vector<VectorXd> pts, gs;
  unsigned long long state = 88172645463325252ULL;
  auto rnd = [&] {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return static_cast<double>(state % 1000003ULL) / 1000002.0;
  };
  for (long k = 0; k < total; ++k) {
    VectorXd x(n);
    long r = k;
    for (Index i = 0; i < n; ++i) {
      const double t = n <= 3 ? static_cast<double>(r % samplesPerAxis) / (samplesPerAxis - 1) : rnd();
      r /= samplesPerAxis;
      x(i) = lower(i) + t * (upper(i) - lower(i));
    }
    m.calc(*d, x, u0);
    pts.push_back(x);
    gs.push_back(d->xnext - A * x);  // g(x) = f(x, 0) - A x
  }
  NonlinearityBound out;
  out.maxAbs = VectorXd::Zero(n);
  for (const auto& g : gs) out.maxAbs = out.maxAbs.cwiseMax(g.cwiseAbs());
  const size_t stride = std::max<size_t>(1, pts.size() / 400);
  for (size_t i = 0; i < pts.size(); i += stride)
    for (size_t j = i + 1; j < pts.size(); j += stride) {
      const double dx = (pts[i] - pts[j]).lpNorm<Eigen::Infinity>();
      if (dx > 1e-12) out.lipschitz = std::max(out.lipschitz, (gs[i] - gs[j]).lpNorm<Eigen::Infinity>() / dx);
    }
  return out;
}

LinearModel::LinearModel(MatrixXd A, MatrixXd B, std::string name, double Ts)
    : A_(std::move(A)), B_(std::move(B)), name_(std::move(name)), Ts_(Ts) {
  requireShape(A_, A_.rows(), A_.rows(), "linear model: A");
  requireShape(B_, A_.rows(), B_.cols(), "linear model: B");
}

void LinearModel::calc(ModelData& d, const VectorXd& x, const VectorXd& u) const {
  d.xnext.noalias() = A_ * x;
  d.xnext.noalias() += B_ * u;
}

void LinearModel::calcDiff(ModelData& d, const VectorXd& x, const VectorXd& u) const {
  calc(d, x, u);
  d.Fx = A_;
  d.Fu = B_;
}

double jacobianDisagreement(const Model& m, const Eigen::VectorXd& box, int points) {
  const Eigen::Index n = m.nx(), nu = m.nu();
  requireSize(box, n, "jacobianDisagreement: box");
  auto d = m.createData();
  unsigned long long seed = 12345;
  auto rnd = [&] {  // a fixed linear congruential sequence in [-1, 1)
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) / 9007199254740992.0 * 2 - 1;
  };
  double worst = 0;
  for (int k = 0; k < points; ++k) {
    Eigen::VectorXd x(n), u(nu);
    for (Eigen::Index i = 0; i < n; ++i) x(i) = box(i) * rnd();
    for (Eigen::Index i = 0; i < nu; ++i) u(i) = rnd();
    m.calcDiff(*d, x, u);
    const Eigen::MatrixXd Fx = d->Fx, Fu = d->Fu;
    for (Eigen::Index j = 0; j < n + nu; ++j) {
      const double h = 1e-6 * std::max(1.0, j < n ? std::abs(x(j)) : std::abs(u(j - n)));
      Eigen::VectorXd xp = x, xm = x, up = u, um = u;
      if (j < n) {
        xp(j) += h;
        xm(j) -= h;
      } else {
        up(j - n) += h;
        um(j - n) -= h;
      }
      const Eigen::VectorXd col = (m.step(xp, up) - m.step(xm, um)) / (2 * h);
      const Eigen::VectorXd mine = j < n ? Eigen::VectorXd(Fx.col(j)) : Eigen::VectorXd(Fu.col(j - n));
      worst = std::max(worst, (col - mine).lpNorm<Eigen::Infinity>() / (1.0 + col.lpNorm<Eigen::Infinity>()));
    }
  }
  return worst;
}

}  // namespace pcmpc::model
