#include "sets/polytope.hpp"

// cddlib's headers must come in this order.
#include <cddlib/setoper.h>
#include <cddlib/cdd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <sstream>
#include <vector>

#include "sets/lp.hpp"
#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::sets {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// cddlib keeps global state: initialise once and serialise every call.
std::mutex& cddMutex() {
  static std::mutex m;
  return m;
}
void cddInit() {
  static std::once_flag once;
  std::call_once(once, [] { dd_set_global_constants(); });
}

struct CddMatrix {
  dd_MatrixPtr ptr = nullptr;
  explicit CddMatrix(dd_MatrixPtr p) : ptr(p) {}
  ~CddMatrix() {
    if (ptr) dd_FreeMatrix(ptr);
  }
  CddMatrix(const CddMatrix&) = delete;
  CddMatrix& operator=(const CddMatrix&) = delete;
};
struct CddPoly {
  dd_PolyhedraPtr ptr = nullptr;
  explicit CddPoly(dd_PolyhedraPtr p) : ptr(p) {}
  ~CddPoly() {
    if (ptr) dd_FreePolyhedra(ptr);
  }
  CddPoly(const CddPoly&) = delete;
  CddPoly& operator=(const CddPoly&) = delete;
};

// Columns of V that differ by more than tol (relative to the scale of V).
MatrixXd uniqueColumns(const MatrixXd& V, double tol) {
  std::vector<Index> keep;
  const double scale = std::max(1.0, V.size() ? V.cwiseAbs().maxCoeff() : 1.0);
  for (Index j = 0; j < V.cols(); ++j) {
    bool dup = false;
    for (Index k : keep)
      if ((V.col(j) - V.col(k)).lpNorm<Eigen::Infinity>() <= tol * scale) {
        dup = true;
        break;
      }
    if (!dup) keep.push_back(j);
  }
  MatrixXd out(V.rows(), static_cast<Index>(keep.size()));
  for (size_t i = 0; i < keep.size(); ++i) out.col(static_cast<Index>(i)) = V.col(keep[i]);
  return out;
}
}  // namespace

Polytope::Polytope(MatrixXd H, VectorXd h) : H_(std::move(H)), h_(std::move(h)) {
  if (H_.rows() != h_.size())
    throw ShapeError("Polytope: H has " + std::to_string(H_.rows()) + " rows but h has size " +
                     std::to_string(h_.size()));
  if (!H_.allFinite()) throw NumericalError("Polytope: H has non-finite entries");
  if (h_.hasNaN()) throw NumericalError("Polytope: h has NaN entries");
  invNorm_.resize(H_.rows());  // distance(): one division-free pass per point (zero rows: 0)
  for (Index i = 0; i < H_.rows(); ++i) {
    const double nrm = H_.row(i).norm();
    invNorm_(i) = nrm > 0 && std::isfinite(1.0 / nrm) ? 1.0 / nrm : 0.0;  // (a subnormal norm: as a zero row)
    zeroRows_ = zeroRows_ || invNorm_(i) == 0.0;
  }
}

Polytope Polytope::box(const VectorXd& lower, const VectorXd& upper) {
  requireSize(upper, lower.size(), "Polytope::box: upper bound");
  const Index n = lower.size();
  std::vector<std::pair<VectorXd, double>> rows;
  for (Index i = 0; i < n; ++i) {
    if (lower(i) > upper(i))
      throw Error("Polytope::box: lower bound " + std::to_string(lower(i)) + " exceeds upper bound " +
                  std::to_string(upper(i)) + " in coordinate " + std::to_string(i));
    if (std::isfinite(upper(i))) rows.emplace_back(VectorXd::Unit(n, i), upper(i));
    if (std::isfinite(lower(i))) rows.emplace_back(-VectorXd::Unit(n, i), -lower(i));
  }
  MatrixXd H(static_cast<Index>(rows.size()), n);
  VectorXd h(static_cast<Index>(rows.size()));
  for (size_t r = 0; r < rows.size(); ++r) {
    H.row(static_cast<Index>(r)) = rows[r].first.transpose();
    h(static_cast<Index>(r)) = rows[r].second;
  }
  return Polytope(H, h);
}

Polytope Polytope::symmetricBox(const VectorXd& halfWidth) {
  if ((halfWidth.array() < 0).any()) throw Error("Polytope::symmetricBox: half widths must be non-negative");
  return box(-halfWidth, halfWidth);
}

Polytope Polytope::point(const VectorXd& p) { return box(p, p); }

namespace {
// Planar convex hull by Andrew's monotone chain: robust where cddlib's floating-point
// arithmetic is not (clusters of nearly coincident points, as in long Minkowski sums).
Polytope hull2d(const MatrixXd& U) {
  std::vector<Eigen::Vector2d> p;
  for (Index j = 0; j < U.cols(); ++j) p.emplace_back(U(0, j), U(1, j));
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const double scale = std::max(1.0, U.cwiseAbs().maxCoeff());
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {  // lower hull
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 1e-12 * scale * scale) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {  // upper hull
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 1e-12 * scale * scale) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);  // counter-clockwise, last point equals the first
  if (h.size() < 3) {
    // a segment (or a point): two facets along it, two caps at its ends
    const Eigen::Vector2d a = p.front(), b = p.back();
    const Eigen::Vector2d t = (b - a).normalized(), nrm(-t.y(), t.x());
    MatrixXd H(4, 2);
    VectorXd hv(4);
    H << nrm.transpose(), -nrm.transpose(), t.transpose(), -t.transpose();
    hv << nrm.dot(a), -nrm.dot(a), t.dot(b), -t.dot(a);
    return Polytope(H, hv);
  }
  MatrixXd H(static_cast<Index>(h.size()), 2);
  VectorXd hv(static_cast<Index>(h.size()));
  for (size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d e = h[(i + 1) % h.size()] - h[i];
    const Eigen::Vector2d nrm = Eigen::Vector2d(e.y(), -e.x()).normalized();  // outward for CCW order
    H.row(static_cast<Index>(i)) = nrm.transpose();
    hv(static_cast<Index>(i)) = nrm.dot(h[i]);
  }
  return Polytope(H, hv);
}
}  // namespace

namespace {
// The facets of conv(columns of U) by cddlib (floating point), or false when cddlib fails (its
// error in err). Caller holds cddMutex and has called cddInit.
bool cddHull(const MatrixXd& U, MatrixXd& H, VectorXd& h, dd_ErrorType& err) {
  const Index n = U.rows();
  CddMatrix M(dd_CreateMatrix(static_cast<dd_rowrange>(U.cols()), static_cast<dd_colrange>(n + 1)));
  M.ptr->representation = dd_Generator;
  M.ptr->numbtype = dd_Real;
  for (Index j = 0; j < U.cols(); ++j) {
    dd_set_d(M.ptr->matrix[j][0], 1.0);
    for (Index i = 0; i < n; ++i) dd_set_d(M.ptr->matrix[j][i + 1], U(i, j));
  }
  err = dd_NoError;
  CddPoly poly(dd_DDMatrix2Poly(M.ptr, &err));
  if (err != dd_NoError || !poly.ptr) return false;
  CddMatrix I(dd_CopyInequalities(poly.ptr));
  std::vector<std::pair<VectorXd, double>> rows;
  for (dd_rowrange r = 0; r < I.ptr->rowsize; ++r) {
    VectorXd a(n);
    const double b = dd_get_d(I.ptr->matrix[r][0]);
    for (Index i = 0; i < n; ++i) a(i) = -dd_get_d(I.ptr->matrix[r][i + 1]);
    if (a.norm() < 1e-14) continue;  // the trivial row 1 >= 0
    rows.emplace_back(a, b);
    if (set_member(r + 1, I.ptr->linset)) rows.emplace_back(-a, -b);
  }
  H.resize(static_cast<Index>(rows.size()), n);
  h.resize(static_cast<Index>(rows.size()));
  for (size_t r = 0; r < rows.size(); ++r) {
    H.row(static_cast<Index>(r)) = rows[r].first.transpose();
    h(static_cast<Index>(r)) = rows[r].second;
  }
  return true;
}
}  // namespace

namespace {
// Whether cddlib's facets describe the hull of P: every point inside (rows scaled to unit
// normals, round-off of the points' size allowed) and the set bounded. Floating-point cddlib can
// return wrong facets without an error on badly scaled input.
bool hullHolds(const MatrixXd& H, const VectorXd& h, const MatrixXd& P) {
  if (H.rows() == 0 || !H.allFinite() || !h.allFinite()) return false;
  const VectorXd nr = H.rowwise().norm();
  if ((nr.array() <= 0).any()) return false;
  // round-off of the points' extent (a cloud 1e-8 wide far from the origin must not pass as a point)
  const double extent = (P.rowwise().maxCoeff() - P.rowwise().minCoeff()).maxCoeff();
  const double tol = 1e-7 * extent + 1e-12 * (1.0 + P.cwiseAbs().maxCoeff());
  const MatrixXd ex = (H * P).colwise() - h;  // rows x points
  if (((ex.array().colwise() / nr.array()) > tol).any()) return false;
  return Polytope(H, h).isBounded();
}
}  // namespace

Polytope Polytope::hull(const MatrixXd& V) {
  const Index n = V.rows();
  if (V.cols() == 0) throw Error("Polytope::hull: no points given");
  if (!V.allFinite()) throw NumericalError("Polytope::hull: points have non-finite coordinates");
  const MatrixXd U = uniqueColumns(V, 1e-12);
  if (U.cols() == 1) return point(U.col(0));
  if (n == 2) return hull2d(U);
  if (n == 1) return box(VectorXd::Constant(1, U.minCoeff()), VectorXd::Constant(1, U.maxCoeff()));
  MatrixXd H;
  VectorXd h;
  dd_ErrorType err = dd_NoError;
  auto facets = [&](const MatrixXd& P) {  // cddlib under its lock (the check's LPs, by GLPK, outside it)
    std::lock_guard<std::mutex> lock(cddMutex());
    cddInit();
    return cddHull(P, H, h, err);
  };
  if (facets(U) && hullHolds(H, h, U)) return Polytope(H, h).normalized();
  // cddlib's floating-point arithmetic failed (an error, or facets that leave points out or do
  // not bound the set): coordinates of very different scales (a cart's metres next to a pole's
  // radians), points a round-off apart (the vertices of a lifted set that project onto almost the
  // same point, a box of half-width 1e-8 added to one of 1e-3). Again in coordinates scaled to
  // [-1, 1] per axis, s = D^-1 (x - c), so that a' s <= b becomes (D^-1 a)' x <= b + (D^-1 a)' c,
  // with points closer than tol (of the extent) merged, tol = 1e-9, 1e-6, 1e-4 in turn, and each
  // facet then moved out to the farthest given point: every point stays inside (an outer
  // approximation, at most tol of the extent larger; exact when nothing was merged).
  const VectorXd lo = U.rowwise().minCoeff(), hi = U.rowwise().maxCoeff();
  const VectorXd c = 0.5 * (lo + hi);
  VectorXd d = 0.5 * (hi - lo);
  const double dmax = d.maxCoeff();
  for (Index i = 0; i < n; ++i)
    if (!(d(i) > 1e-12 * dmax)) d(i) = std::max(dmax, 1.0);  // a flat axis: not scaled (cddlib keeps it as an equality)
  const MatrixXd Sall = d.cwiseInverse().asDiagonal() * (U.colwise() - c);
  const dd_ErrorType first = err;
  for (const double tol : {1e-9, 1e-6, 1e-4}) {
    const MatrixXd S = uniqueColumns(Sall, tol);
    if (S.cols() == 1) return point(c + d.cwiseProduct(S.col(0)));
    if (!facets(S)) continue;
    h = h.cwiseMax((H * Sall).rowwise().maxCoeff());  // every given point inside
    if (!hullHolds(H, h, Sall)) continue;
    const MatrixXd Hx = H * d.cwiseInverse().asDiagonal();
    const VectorXd hx = h + Hx * c;
    return Polytope(Hx, hx).normalized();
  }
  std::ostringstream os;
  os << "Polytope::hull: cddlib failed on " << U.cols() << " points in " << n << " dimensions (box " << lo.transpose() << " .. "
     << hi.transpose() << "; cddlib error " << first << ", then " << err << " with scaled and merged coordinates; " << dd_NoError
     << " = none, the facets found did not hold the points)";
  throw NumericalError(os.str());
}

double Polytope::support(const VectorXd& d) const {
  requireSize(d, dim(), "Polytope::support: direction");
  if (numConstraints() == 0) return d.isZero() ? 0.0 : kInf;
  LinearProgram lp(H_, h_);
  const LpResult r = lp.maximize(d);
  switch (r.status) {
    case LpStatus::Optimal: return r.value;
    case LpStatus::Unbounded: return kInf;
    case LpStatus::Infeasible: return -kInf;
    case LpStatus::Failed: break;
  }
  throw NumericalError("Polytope::support: LP failed for " + describe());
}

VectorXd Polytope::supports(const MatrixXd& D) const {
  requireShape(D, D.rows(), dim(), "Polytope::supports: directions");
  VectorXd out(D.rows());
  if (numConstraints() == 0) {
    for (Index i = 0; i < D.rows(); ++i) out(i) = D.row(i).isZero() ? 0.0 : kInf;
    return out;
  }
  LinearProgram lp(H_, h_);
  for (Index i = 0; i < D.rows(); ++i) {
    const LpResult r = lp.maximize(D.row(i).transpose());
    if (r.status == LpStatus::Optimal)
      out(i) = r.value;
    else if (r.status == LpStatus::Unbounded)
      out(i) = kInf;
    else if (r.status == LpStatus::Infeasible)
      out(i) = -kInf;
    else
      throw NumericalError("Polytope::supports: LP failed for " + describe());
  }
  return out;
}

double Polytope::violation(const VectorXd& x) const {
  requireSize(x, dim(), "Polytope::violation: point");
  if (numConstraints() == 0) return -kInf;
  return (H_ * x - h_).maxCoeff();
}

double Polytope::distance(const VectorXd& x) const {
  requireSize(x, dim(), "Polytope::distance: point");
  // column by column over chunks of rows (contiguous, no allocation), then the largest scaled excess
  double d = -kInf;
  const Index k = numConstraints(), n = dim();
  constexpr Index kChunk = 64;
  double r[kChunk];
  for (Index i0 = 0; i0 < k; i0 += kChunk) {
    const Index c = std::min(kChunk, k - i0);
    for (Index i = 0; i < c; ++i) r[i] = -h_(i0 + i);
    for (Index j = 0; j < n; ++j) {
      const double xj = x(j);
      const double* col = H_.data() + j * k + i0;
      for (Index i = 0; i < c; ++i) r[i] += col[i] * xj;
    }
    const double* inv = invNorm_.data() + i0;
    if (!zeroRows_)
      for (Index i = 0; i < c; ++i) d = std::max(d, r[i] * inv[i]);
    else
      for (Index i = 0; i < c; ++i)
        if (inv[i] > 0) d = std::max(d, r[i] * inv[i]);
        else if (r[i] > 0) d = kInf;  // a zero row with a negative bound: the set is empty
  }
  return d;
}

bool Polytope::contains(const VectorXd& x, double tol) const {
  requireSize(x, dim(), "Polytope::contains: point");
  return numConstraints() == 0 || distance(x) <= tol;
}

bool Polytope::contains(const Polytope& other, double tol) const {
  if (other.dim() != dim())
    throw ShapeError("Polytope::contains: dimension " + std::to_string(other.dim()) + " vs " + std::to_string(dim()));
  if (other.isEmpty()) return true;
  const VectorXd s = other.supports(H_);
  for (Index i = 0; i < numConstraints(); ++i)
    if (s(i) - h_(i) > tol * (1.0 + std::abs(h_(i)))) return false;
  return true;
}

Polytope::Ball Polytope::chebyshevBall() const {
  const Index n = dim();
  Ball ball;
  ball.centre = VectorXd::Zero(n);
  if (numConstraints() == 0) {
    ball.radius = kInf;
    return ball;
  }
  // max r  s.t.  H_i x + ||H_i|| r <= h_i,  r <= 1 + max|h| (keeps unbounded sets finite; a huge
  // cap would loosen GLPK's bound tolerance)
  MatrixXd A(numConstraints(), n + 1);
  A.leftCols(n) = H_;
  A.col(n) = H_.rowwise().norm();
  VectorXd lo = VectorXd::Constant(n + 1, -kInf), hi = VectorXd::Constant(n + 1, kInf);
  hi(n) = 1.0 + (h_.array().isFinite()).select(h_.cwiseAbs(), 0.0).maxCoeff();
  LinearProgram lp(A, h_, lo, hi);
  const LpResult r = lp.maximize(VectorXd::Unit(n + 1, n));
  if (r.status != LpStatus::Optimal) throw NumericalError("Polytope::chebyshevBall: LP " + std::string(toString(r.status)));
  ball.centre = r.x.head(n);
  ball.radius = r.x(n);
  return ball;
}

bool Polytope::isEmpty(double tol) const {
  if (numConstraints() == 0) return false;
  return chebyshevBall().radius < -tol;
}

bool Polytope::isBounded() const {
  const Index n = dim();
  MatrixXd D(2 * n, n);
  D << MatrixXd::Identity(n, n), -MatrixXd::Identity(n, n);
  return supports(D).allFinite() || isEmpty();
}

std::pair<VectorXd, VectorXd> Polytope::boundingBox() const {
  const Index n = dim();
  MatrixXd D(2 * n, n);
  D << MatrixXd::Identity(n, n), -MatrixXd::Identity(n, n);
  const VectorXd s = supports(D);
  return {-s.tail(n), s.head(n)};
}

Polytope Polytope::intersect(const Polytope& other) const {
  if (other.dim() != dim())
    throw ShapeError("Polytope::intersect: dimension " + std::to_string(other.dim()) + " vs " + std::to_string(dim()));
  MatrixXd H(numConstraints() + other.numConstraints(), dim());
  VectorXd h(H.rows());
  H << H_, other.H_;
  h << h_, other.h_;
  return Polytope(H, h);
}

Polytope Polytope::preimage(const MatrixXd& A, const VectorXd& b) const {
  requireShape(A, dim(), A.cols(), "Polytope::preimage: map");
  requireSize(b, dim(), "Polytope::preimage: offset");
  return Polytope(H_ * A, h_ - H_ * b);
}

Polytope Polytope::preimage(const MatrixXd& A) const { return preimage(A, VectorXd::Zero(dim())); }

Polytope Polytope::image(const MatrixXd& A, const VectorXd& b) const {
  requireShape(A, A.rows(), dim(), "Polytope::image: map");
  requireSize(b, A.rows(), "Polytope::image: offset");
  if (A.rows() == A.cols()) {
    const Eigen::FullPivLU<MatrixXd> lu(A);
    if (lu.isInvertible() && lu.rcond() > 1e-12) {
      const MatrixXd Ainv = lu.inverse();
      return Polytope(H_ * Ainv, h_ + H_ * Ainv * b);  // {y : H A^{-1}(y - b) <= h}
    }
  }
  const MatrixXd V = vertices();
  return hull((A * V).colwise() + b);
}

Polytope Polytope::image(const MatrixXd& A) const { return image(A, VectorXd::Zero(A.rows())); }

namespace {
// P as the box lo <= x <= hi when every row bounds one coordinate and every coordinate is bounded
// from both sides (the tightest row of each kind), and the box is not empty
bool asBox(const Polytope& P, VectorXd& lo, VectorXd& hi) {
  const Index n = P.dim();
  lo = VectorXd::Constant(n, -std::numeric_limits<double>::infinity());
  hi = VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  for (Index r = 0; r < P.numConstraints(); ++r) {
    Index at = -1;
    for (Index i = 0; i < n; ++i)
      if (P.H()(r, i) != 0.0) {
        if (at >= 0) return false;
        at = i;
      }
    if (at < 0) return false;
    const double a = P.H()(r, at), b = P.h()(r) / a;
    if (a > 0) hi(at) = std::min(hi(at), b);
    else lo(at) = std::max(lo(at), b);
  }
  return lo.allFinite() && hi.allFinite() && (lo.array() <= hi.array()).all();
}
}  // namespace

Polytope Polytope::minkowskiSum(const Polytope& other) const {
  if (other.dim() != dim())
    throw ShapeError("Polytope::minkowskiSum: dimension " + std::to_string(other.dim()) + " vs " + std::to_string(dim()));
  // two boxes: the box of the summed bounds, exactly (no vertices, no hull: a box of half-width
  // 1e-8 added to one of 1e-3 is a round-off cluster for cddlib)
  VectorXd lo1, hi1, lo2, hi2;
  if (asBox(*this, lo1, hi1) && asBox(other, lo2, hi2)) return box(lo1 + lo2, hi1 + hi2);
  const MatrixXd V = vertices(), W = other.vertices();
  MatrixXd S(dim(), V.cols() * W.cols());
  for (Index i = 0; i < V.cols(); ++i)
    for (Index j = 0; j < W.cols(); ++j) S.col(i * W.cols() + j) = V.col(i) + W.col(j);
  return hull(S);
}

Polytope Polytope::pontryagin(const SupportSet& S) const {
  if (S.dim() != dim())
    throw ShapeError("Polytope::pontryagin: dimension " + std::to_string(S.dim()) + " vs " + std::to_string(dim()));
  VectorXd h = h_;
  for (Index i = 0; i < numConstraints(); ++i) h(i) -= S.support(H_.row(i).transpose());  // X (-) E row-wise
  return Polytope(H_, h);
}

Polytope Polytope::translate(const VectorXd& x) const {
  requireSize(x, dim(), "Polytope::translate: offset");
  return Polytope(H_, h_ + H_ * x);
}

Polytope Polytope::scale(double s) const {
  if (!(s > 0)) throw Error("Polytope::scale: factor must be positive");
  return Polytope(H_, h_ * s);
}

Polytope Polytope::normalized() const {
  std::vector<Index> keep;
  bool infeasibleZeroRow = false;
  for (Index i = 0; i < numConstraints(); ++i) {
    if (H_.row(i).norm() > 1e-14)
      keep.push_back(i);
    else if (h_(i) < 0)
      infeasibleZeroRow = true;
  }
  MatrixXd H(static_cast<Index>(keep.size()) + (infeasibleZeroRow ? 2 : 0), dim());
  VectorXd h(H.rows());
  for (size_t r = 0; r < keep.size(); ++r) {
    const double nrm = H_.row(keep[r]).norm();
    H.row(static_cast<Index>(r)) = H_.row(keep[r]) / nrm;
    h(static_cast<Index>(r)) = h_(keep[r]) / nrm;
  }
  if (infeasibleZeroRow) {  // keep the set empty in a form every algorithm understands
    H.row(H.rows() - 2) = VectorXd::Unit(dim(), 0).transpose();
    H.row(H.rows() - 1) = -VectorXd::Unit(dim(), 0).transpose();
    h(H.rows() - 2) = -1.0;
    h(H.rows() - 1) = -1.0;
  }
  return Polytope(H, h);
}

Polytope Polytope::removeRedundant(double tol) const {
  const Polytope P = normalized();
  if (P.numConstraints() == 0 || P.isEmpty()) return P;
  const Index m = P.numConstraints();
  // Exact duplicates first (cheap), then one LP per remaining row.
  std::vector<bool> active(static_cast<size_t>(m), true);
  for (Index i = 0; i < m; ++i)
    for (Index j = 0; j < i; ++j)
      if (active[static_cast<size_t>(j)] && (P.H_.row(i) - P.H_.row(j)).norm() < 1e-12) {
        if (P.h_(i) >= P.h_(j)) {
          active[static_cast<size_t>(i)] = false;
        } else {
          active[static_cast<size_t>(j)] = false;
        }
        break;
      }
  LinearProgram lp(P.H_, P.h_);
  for (Index i = 0; i < m; ++i)
    if (!active[static_cast<size_t>(i)]) lp.setRowBound(i, kInf);
  for (Index i = 0; i < m; ++i) {
    if (!active[static_cast<size_t>(i)]) continue;
    lp.setRowBound(i, P.h_(i) + 1.0);
    const LpResult r = lp.maximize(P.H_.row(i).transpose());
    if (r.status == LpStatus::Optimal && r.value <= P.h_(i) + tol * (1.0 + std::abs(P.h_(i)))) {
      active[static_cast<size_t>(i)] = false;
      lp.setRowBound(i, kInf);
    } else {
      lp.setRowBound(i, P.h_(i));
    }
  }
  const Index k = static_cast<Index>(std::count(active.begin(), active.end(), true));
  MatrixXd H(k, dim());
  VectorXd h(k);
  Index r = 0;
  for (Index i = 0; i < m; ++i)
    if (active[static_cast<size_t>(i)]) {
      H.row(r) = P.H_.row(i);
      h(r++) = P.h_(i);
    }
  return Polytope(H, h);
}

MatrixXd Polytope::vertices() const {
  const Index n = dim();
  if (numConstraints() == 0) throw Error("Polytope::vertices: the set is unbounded (no constraints)");
  const Polytope P = normalized();
  if (P.isEmpty()) return MatrixXd(n, 0);
  // a box smaller than cddlib's zero tolerance (~1e-7: it would see one point): its 2^n corners
  VectorXd lo, hi;
  if (n <= 16 && asBox(P, lo, hi) && (hi - lo).maxCoeff() < 1e-5) {
    std::vector<Index> wide;  // the axes with hi > lo: 2^(their number) distinct corners
    for (Index i = 0; i < n; ++i)
      if (hi(i) > lo(i)) wide.push_back(i);
    MatrixXd V(n, Index(1) << wide.size());
    for (Index c = 0; c < V.cols(); ++c) {
      V.col(c) = lo;
      for (size_t b = 0; b < wide.size(); ++b)
        if ((c >> b) & 1) V(wide[b], c) = hi(wide[b]);
    }
    return V;
  }
  std::lock_guard<std::mutex> lock(cddMutex());
  cddInit();
  CddMatrix M(dd_CreateMatrix(static_cast<dd_rowrange>(P.numConstraints()), static_cast<dd_colrange>(n + 1)));
  M.ptr->representation = dd_Inequality;
  M.ptr->numbtype = dd_Real;
  for (Index i = 0; i < P.numConstraints(); ++i) {
    dd_set_d(M.ptr->matrix[i][0], P.h_(i));  // cddlib rows are [b, -A] for b - A x >= 0
    for (Index j = 0; j < n; ++j) dd_set_d(M.ptr->matrix[i][j + 1], -P.H_(i, j));
  }
  dd_ErrorType err = dd_NoError;
  CddPoly poly(dd_DDMatrix2Poly(M.ptr, &err));
  if (err != dd_NoError || !poly.ptr) throw NumericalError("Polytope::vertices: cddlib failed (error " + std::to_string(err) + ")");
  CddMatrix G(dd_CopyGenerators(poly.ptr));
  std::vector<VectorXd> pts;
  for (dd_rowrange r = 0; r < G.ptr->rowsize; ++r) {
    const double t = dd_get_d(G.ptr->matrix[r][0]);
    if (t < 0.5 || set_member(r + 1, G.ptr->linset))
      throw Error("Polytope::vertices: the set is unbounded: " + describe());
    VectorXd v(n);
    for (Index j = 0; j < n; ++j) v(j) = dd_get_d(G.ptr->matrix[r][j + 1]) / t;
    pts.push_back(v);
  }
  MatrixXd V(n, static_cast<Index>(pts.size()));
  for (size_t j = 0; j < pts.size(); ++j) V.col(static_cast<Index>(j)) = pts[j];
  return uniqueColumns(V, 1e-10);
}

MatrixXd Polytope::vertices2dOrdered() const {
  if (dim() != 2) throw ShapeError("Polytope::vertices2dOrdered: needs a 2-D set, got dimension " + std::to_string(dim()));
  MatrixXd V = vertices();
  if (V.cols() < 3) return V;
  const VectorXd c = V.rowwise().mean();
  std::vector<std::pair<double, Index>> ang;
  for (Index j = 0; j < V.cols(); ++j) ang.emplace_back(std::atan2(V(1, j) - c(1), V(0, j) - c(0)), j);
  std::sort(ang.begin(), ang.end());
  MatrixXd out(2, V.cols());
  for (Index j = 0; j < V.cols(); ++j) out.col(j) = V.col(ang[static_cast<size_t>(j)].second);
  return out;
}

std::string Polytope::describe() const {
  std::ostringstream os;
  os << "polytope in R^" << dim() << " with " << numConstraints() << " halfspaces";
  return os.str();
}

}  // namespace pcmpc::sets
