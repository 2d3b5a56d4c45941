#include "goldfarb_idnani.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <string>

#include "util/error.hpp"

namespace pcmpc::plugins {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using solver::QpProblem;
using solver::QpSolution;
using solver::QpStatus;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

void GoldfarbIdnani::resize(Index n, Index m) {
  // the constraint buffers only grow (their heads are used): a problem whose row count changes
  // between solves reuses them
  J_.resize(n, n);
  R_.resize(n, n);
  if (b0_.size() < m) {
    b0_.resize(m);
    rowNorm_.resize(m);
    s_.resize(m);
    invNorm_.resize(m);
    thr_.resize(m);
    d2_.resize(m);
  }
  if (u_.size() < std::max(n, m)) u_.resize(std::max(n, m));
  if (mark_.size() < static_cast<size_t>(m)) mark_.resize(static_cast<size_t>(m), 0);  // (all 0 between solves)
  x_.resize(n);
  z_.resize(n);
  d_.resize(n);
  r_.resize(n);
  gvec_.resize(n);
  bA_.resize(n);
  y1_.resize(n);
  J2g_.resize(n);
  tmp_.resize(n);
  normal_.resize(n);
  active_.clear();
  active_.reserve(static_cast<size_t>(std::max(n, m)));
  skipped_.clear();
  skipped_.reserve(static_cast<size_t>(m));  // (no allocation within the capacity)
}

namespace {
// (p, q) <- (c p + s q, -s p + c q) over two distinct columns of n entries (vectorised: they do not alias)
inline void rotateColumns(double* __restrict p, double* __restrict q, Index n, double c, double s) {
  for (Index i = 0; i < n; ++i) {
    const double a = p[i], b = q[i];
    p[i] = c * a + s * b;
    q[i] = -s * a + c * b;
  }
}
}  // namespace

bool GoldfarbIdnani::addToFactorization(const Eigen::Ref<const VectorXd>& normal) {
  d_.noalias() = J_.transpose() * normal;  // (Eigen's kernel: faster here than a dot product per column)
  // Givens rotations zero d(q+1..n-1) into d(q); the same rotations act on J's columns.
  double* const J = J_.data();
  for (Index j = n_ - 1; j > q_; --j) {
    const double a = d_(j - 1), b = d_(j);
    if (b == 0.0) continue;
    const double h = std::sqrt(a * a + b * b);  // (not hypot: 5 % of a solve, and no entry is near overflow)
    if (h == 0.0) continue;  // both underflow
    const double c = a / h, s = b / h;
    d_(j - 1) = h;
    d_(j) = 0.0;
    rotateColumns(J + (j - 1) * n_, J + j * n_, n_, c, s);
  }
  if (std::abs(d_(q_)) <= 1e-12 * std::max(1.0, d_.head(q_ + 1).norm())) return false;  // dependent
  R_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
  ++q_;
  return true;
}

void GoldfarbIdnani::dropFromFactorization(int k) {
  // remove column k of R, then restore upper-triangular form with Givens on rows (columns of J)
  for (int j = k; j < q_ - 1; ++j) R_.col(j).head(j + 2) = R_.col(j + 1).head(j + 2);
  for (int j = k; j < q_ - 1; ++j) {
    const double a = R_(j, j), b = R_(j + 1, j);
    if (b == 0.0) continue;
    const double h = std::sqrt(a * a + b * b);
    if (h == 0.0) continue;
    const double c = a / h, s = b / h;
    for (int col = j; col < q_ - 1; ++col) {
      const double p = R_(j, col), q = R_(j + 1, col);
      R_(j, col) = c * p + s * q;
      R_(j + 1, col) = -s * p + c * q;
    }
    R_(j + 1, j) = 0.0;
    rotateColumns(J_.data() + j * n_, J_.data() + (j + 1) * n_, n_, c, s);
  }
  active_.erase(active_.begin() + k);
  for (int j = k; j < q_ - 1; ++j) u_(j) = u_(j + 1);
  --q_;
}

void GoldfarbIdnani::facePoint() {
  // Optimum on the face N_A' x = b_A:  x = J1 R^{-T} b_A - J2 J2' g,  u = R^{-1} (R^{-T} b_A + J1' g)
  // (member buffers: no allocation)
  auto y1 = y1_.head(q_);
  for (int j = 0; j < q_; ++j) y1(j) = b0_(active_[static_cast<size_t>(j)]);
  const auto Rq = R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>();
  Rq.transpose().solveInPlace(y1);
  auto J2g = J2g_.head(n_ - q_);
  J2g.noalias() = J_.rightCols(n_ - q_).transpose() * gvec_;
  x_.noalias() = J_.leftCols(q_) * y1;
  x_.noalias() -= J_.rightCols(n_ - q_) * J2g;
  auto uq = u_.head(q_);
  uq = y1;
  uq.noalias() += J_.leftCols(q_).transpose() * gvec_;
  Rq.solveInPlace(uq);
}

GoldfarbIdnani::Factorization* GoldfarbIdnani::factorize(const MatrixXd& H, std::uint64_t matricesId) {
  auto compute = [this, &H](Factorization& f) {
    ++factorizations_count_;
    f.serial = ++factorizationSerial_;
    f.llt.compute(H);
    if (f.llt.info() != Eigen::Success) return false;
    f.J0.setIdentity(H.rows(), H.rows());
    f.llt.matrixU().solveInPlace(f.J0);
    return true;
  };
  if (opt_.keptFactorizations == 0) return compute(scratch_) ? &scratch_ : nullptr;
  for (size_t i = factorizations_.size(); i-- > 0;)
    if ((matricesId != 0 && factorizations_[i].matricesId == matricesId) ||
        (factorizations_[i].H.rows() == H.rows() && factorizations_[i].H == H)) {
      if (i + 1 != factorizations_.size()) std::rotate(factorizations_.begin() + static_cast<long>(i),
                                                       factorizations_.begin() + static_cast<long>(i) + 1, factorizations_.end());
      if (matricesId != 0) factorizations_.back().matricesId = matricesId;  // (found by it next time)
      return &factorizations_.back();
    }
  Factorization f;
  f.H = H;
  f.matricesId = matricesId;
  if (!compute(f)) return nullptr;  // (a Hessian that is not positive definite evicts nothing)
  if (factorizations_.size() >= opt_.keptFactorizations) factorizations_.erase(factorizations_.begin());
  factorizations_.push_back(std::move(f));
  return &factorizations_.back();
}

Index GoldfarbIdnani::rowNorms(const MatrixXd& Ain, Eigen::Ref<VectorXd> rn) {
  const Index all = Ain.rows();
  rn.setZero();
  for (Index j = 0; j < Ain.cols(); ++j) rn += Ain.col(j).cwiseAbs2();
  Index zeroTail = 0;
  while (zeroTail < all && rn(all - 1 - zeroTail) == 0.0) ++zeroTail;
  for (Index i = 0; i < all; ++i) {
    const double nr = std::sqrt(rn(i));
    rn(i) = nr > 0 ? nr : 1.0;
  }
  return zeroTail;
}

const GoldfarbIdnani::RowNorms* GoldfarbIdnani::knownRows(const QpProblem& p) {
  if (p.matricesId == 0) return nullptr;
  for (size_t i = rowNorms_.size(); i-- > 0;)
    if (rowNorms_[i].id == p.matricesId && rowNorms_[i].norm.size() == p.Ain.rows()) {
      if (i + 1 != rowNorms_.size())
        std::rotate(rowNorms_.begin() + static_cast<long>(i), rowNorms_.begin() + static_cast<long>(i) + 1, rowNorms_.end());
      return &rowNorms_.back();
    }
  return nullptr;
}

void GoldfarbIdnani::keepRows(const QpProblem& p, const Eigen::Ref<const VectorXd>& norms, Index zeroTail) {
  if (p.matricesId == 0 || opt_.keptFactorizations == 0) return;
  if (rowNorms_.size() >= opt_.keptFactorizations) rowNorms_.erase(rowNorms_.begin());
  rowNorms_.reserve(opt_.keptFactorizations);
  RowNorms e;  // (allocates: once per problem id kept, at set-up when the caller prepares it)
  e.id = p.matricesId;
  e.norm = norms;
  e.inv = norms.cwiseInverse();
  e.zeroTail = zeroTail;
  rowNorms_.push_back(std::move(e));
}

GoldfarbIdnani::Face* GoldfarbIdnani::faceOf(std::uint64_t id, Index n) {
  for (size_t i = faces_.size(); i-- > 0;)
    if (faces_[i].id == id) {
      if (i + 1 != faces_.size())
        std::rotate(faces_.begin() + static_cast<long>(i), faces_.begin() + static_cast<long>(i) + 1, faces_.end());
      return &faces_.back();
    }
  // a new id: a new entry while fewer than keptFactorizations are kept, else the oldest one's
  // buffers (no allocation when its size is the same)
  if (faces_.size() < opt_.keptFactorizations) {
    faces_.reserve(opt_.keptFactorizations);
    faces_.emplace_back();
  } else {
    std::rotate(faces_.begin(), faces_.begin() + 1, faces_.end());
  }
  Face& f = faces_.back();
  f.id = id;
  f.serial = -1;
  f.q = 0;
  f.reuses = 0;
  if (f.J.rows() != n || f.J.cols() != n) f.J.resize(n, n);
  if (f.R.rows() != n || f.R.cols() != n) f.R.resize(n, n);
  f.active.reserve(static_cast<size_t>(n));
  return &f;
}

void GoldfarbIdnani::hotStart(const QpProblem& p, const solver::QpWarmStart& warm) {
  // J, R and active_ hold the last face of this problem (same Hessian factorisation, same rows):
  // drop the rows the warm start does not name, from the last one (the cheapest drops), then add
  // those it names that are not on the face (each removal and addition keeps J' N_A = [R; 0])
  for (int idx : warm.activeSet) {
    const Index c = meq_ + idx;
    if (idx >= 0 && c < m_) mark_[static_cast<size_t>(c)] = 1;
  }
  for (int j = q_; j-- > 0;) {
    const int c = active_[static_cast<size_t>(j)];
    if (c >= m_ || mark_[static_cast<size_t>(c)] != 1) dropFromFactorization(j);  // (m_ may be smaller: fewer padding rows)
  }
  for (int c : active_) mark_[static_cast<size_t>(c)] = 2;  // on the face already
  for (int idx : warm.activeSet) {
    const Index c = meq_ + idx;
    if (idx < 0 || c >= m_ || mark_[static_cast<size_t>(c)] != 1) continue;
    mark_[static_cast<size_t>(c)] = 2;  // (a repeated index is added once)
    if (q_ >= n_) continue;
    normalOf(c, p);
    if (addToFactorization(normal_)) active_.push_back(static_cast<int>(c));
  }
  for (int idx : warm.activeSet) {
    const Index c = meq_ + idx;
    if (idx >= 0 && c < m_) mark_[static_cast<size_t>(c)] = 0;
  }
}

void GoldfarbIdnani::prepare(const QpProblem& p) {
  if (opt_.keptFactorizations > 0 && p.H.rows() == p.H.cols()) factorize(p.H, p.matricesId);
  if (p.matricesId != 0 && opt_.keptFactorizations > 0 && p.H.rows() == p.H.cols() && p.beq.size() == 0)
    faceOf(p.matricesId, p.H.rows());  // (its buffers, now rather than at the first solve)
  if (p.matricesId == 0 || opt_.keptFactorizations == 0 || p.Ain.cols() != p.H.rows() || knownRows(p)) return;
  if (p.rowProduct) checkRowProduct(p);  // (before the rows are kept: a refused product is not kept under its id)
  VectorXd rn(p.Ain.rows());
  const Index zeroTail = rowNorms(p.Ain, rn);
  keepRows(p, rn, zeroTail);
}

void GoldfarbIdnani::checkRowProduct(const QpProblem& p) {
  // the caller's structured product against the dense one, at a point that touches every column
  // (once per problem id, at set-up): a product that disagrees with Ain is the caller's bug
  VectorXd x(p.Ain.cols()), structured(p.Ain.rows());
  for (Index j = 0; j < x.size(); ++j) x(j) = 1.0 + 0.37 * static_cast<double>(j % 7) - 0.11 * static_cast<double>(j % 3);
  const VectorXd dense = p.Ain * x;
  p.rowProduct->multiply(x, structured);
  const double scale = 1.0 + dense.lpNorm<Eigen::Infinity>();
  const double diff = (structured - dense).lpNorm<Eigen::Infinity>();
  if (!(diff <= 1e-9 * scale)) {
    Index worst = 0;
    (structured - dense).cwiseAbs().maxCoeff(&worst);
    throw Error("dense-active-set: the problem's row product (QpProblem::rowProduct) disagrees with Ain (" +
                std::to_string(p.Ain.rows()) + " x " + std::to_string(p.Ain.cols()) + ") by " + std::to_string(diff) +
                " at row " + std::to_string(worst) + "; it must compute Ain x for every row");
  }
}

QpSolution GoldfarbIdnani::solve(const QpProblem& p, const solver::QpWarmStart* warm) {
  QpSolution out;
  solveInto(p, warm, out);
  return out;
}

void GoldfarbIdnani::normalOf(Index c, const QpProblem& p) {
  // constraint c in Goldfarb-Idnani's form n_c' x >= b0_c, scaled to unit norm: equalities
  // a'x = b as is, inequalities a'x <= b as (-a)'x >= -b (a column of the problem's rows)
  if (c < meq_)
    normal_ = p.Aeq.row(c).transpose() / rowNorm_(c);
  else
    normal_ = p.Ain.row(c - meq_).transpose() * (-1.0 / rowNorm_(c));
}

void GoldfarbIdnani::solveInto(const QpProblem& p, const solver::QpWarmStart* warm, QpSolution& out) {
  // A hot start that ends without an optimum (its face's row order can leave R worse conditioned
  // than the warm start's own order would, and a degenerate problem can take another path) is
  // solved again from L^{-T}, within what is left of the same iteration and time budgets: the hot
  // start never gives a worse verdict than the warm start alone, only a faster one.
  const auto t0 = std::chrono::steady_clock::now();
  if (solveOnce(p, warm, out, true, t0, 0) && out.status != QpStatus::Optimal && out.status != QpStatus::TimeLimit) {
    ++hotRetries_;
    solveOnce(p, warm, out, false, t0, out.iterations);  // (its iterations counted on top of the first attempt's)
  }
}

bool GoldfarbIdnani::solveOnce(const QpProblem& p, const solver::QpWarmStart* warm, QpSolution& out, bool allowHot,
                               std::chrono::steady_clock::time_point t0, int iterationsBefore) {
  solver::checkShapes(p);
  out.status = QpStatus::NumericalFailure;
  out.objective = 0.0;
  out.iterations = 0;
  out.activeSet.clear();
  n_ = p.H.rows();
  out.activeSet.reserve(static_cast<size_t>(n_));  // at most n active rows
  meq_ = p.beq.size();
  resize(n_, meq_ + p.bin.size());  // the buffers for every row the problem may use
  gvec_ = p.g;
  // The rows are used where they are (no normalised copy): the slacks of all inequalities are one
  // column-major product Ain x, scaled by the row norms of one column-wise pass.
  for (Index i = 0; i < meq_; ++i) {
    const double nr = p.Aeq.row(i).norm();
    rowNorm_(i) = nr > 0 ? nr : 1.0;
    b0_(i) = p.beq(i) / rowNorm_(i);
  }
  llt_ = factorize(p.H, p.matricesId);
  if (!llt_) {
    out.status = QpStatus::NumericalFailure;
    return false;
  }
  Index mIn = p.bin.size();
  if (mIn > 0) {
    const Index all = mIn;
    auto rn = rowNorm_.segment(meq_, all);
    // the rows' norms (zero rows as 1) and how many trailing rows are zero: derived once for
    // problems whose matrices the caller says are unchanged (QpProblem::matricesId)
    const RowNorms* known = knownRows(p);
    Index zeroTail = 0;
    if (known) {
      rn = known->norm;
      zeroTail = known->zeroTail;
    } else {
      // a problem not prepared: its product is checked when its rows are kept, once per id (a
      // problem without an id is not checked: the check allocates)
      if (p.rowProduct && p.matricesId != 0 && opt_.keptFactorizations > 0) checkRowProduct(p);
      zeroTail = rowNorms(p.Ain, rn);
      keepRows(p, rn, zeroTail);
    }
    // trailing rows 0 x <= b with b >= 0 hold for every x (a caller's padding of a fixed-size
    // buffer): left out of the method
    while (mIn > all - zeroTail && p.bin(mIn - 1) >= 0) --mIn;
    b0_.segment(meq_, mIn) = -p.bin.head(mIn).cwiseQuotient(rn.head(mIn));
    // the slack test of the main loop without a division per row: distances d = (Ain x - b) / |a|
    // against the threshold tolerance (1 + |b0|) + tolerance |x|_inf
    if (known)
      invNorm_.head(mIn) = known->inv.head(mIn);
    else
      invNorm_.head(mIn) = rn.head(mIn).cwiseInverse();
    thr_.head(mIn) = opt_.tolerance * (1.0 + b0_.segment(meq_, mIn).array().abs());
  }
  m_ = meq_ + mIn;
  // a problem without equalities whose matrices the caller keeps: its last face, if it was built on
  // this factorisation, is where a warm start begins (hotStart)
  Face* const face = (p.matricesId != 0 && opt_.keptFactorizations > 0 && meq_ == 0) ? faceOf(p.matricesId, n_) : nullptr;
  const bool hot = allowHot && face && warm && !warm->activeSet.empty() && face->serial == llt_->serial &&
                   face->reuses < kFaceReuses && face->J.rows() == n_;
  const int reuses = hot ? face->reuses + 1 : 0;
  if (hot) {
    ++hotStarts_;
    J_.swap(face->J);
    R_.swap(face->R);
    active_.assign(face->active.begin(), face->active.end());  // (within the capacity reserved)
    q_ = face->q;
    face->serial = -1;  // taken: given back at the end of this solve
  } else {
    J_ = llt_->J0;  // J = L^{-T}
    q_ = 0;
  }
  x_ = -p.g;  // unconstrained minimum
  llt_->llt.solveInPlace(x_);
  int iterations = iterationsBefore;
  auto timeUp = [&] {
    return opt_.timeLimit > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > opt_.timeLimit;
  };
  auto slack = [&](Index i) { return normal_.dot(x_) - b0_(i); };  // of the constraint in normal_
  auto tol = [&](Index i) { return opt_.tolerance * (1.0 + std::abs(b0_(i)) + x_.lpNorm<Eigen::Infinity>()); };

  // The full-step / partial-step loop for one constraint p (Goldfarb-Idnani step 2), whose
  // normal is in normal_. Returns false when the problem is infeasible.
  auto addConstraint = [&](Index pc, bool equality) -> bool {
    double up = 0.0;  // multiplier of the constraint being added
    for (;;) {
      ++iterations;
      d_.noalias() = J_.transpose() * normal_;
      z_.noalias() = J_.rightCols(n_ - q_) * d_.tail(n_ - q_);
      if (q_ > 0) {
        r_.head(q_) = d_.head(q_);
        R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>().solveInPlace(r_.head(q_));
      }
      // partial step: largest t keeping the active inequalities' multipliers >= 0
      double t1 = kInf;
      int k = -1;
      if (!equality)
        for (int j = 0; j < q_; ++j)
          if (active_[static_cast<size_t>(j)] >= meq_ && r_(j) > 0.0 && u_(j) / r_(j) < t1) {
            t1 = u_(j) / r_(j);
            k = j;
          }
      // full step: the step that makes constraint pc active
      const double zn = z_.dot(normal_);
      const double sp = slack(pc);
      const double t2 = (z_.norm() > 1e-14 && std::abs(zn) > 1e-300) ? -sp / zn : kInf;
      if (equality && !std::isfinite(t2)) return std::abs(sp) <= tol(pc);  // dependent equality
      const double t = std::min(t1, t2);
      if (!std::isfinite(t)) return false;  // no step can satisfy pc: infeasible
      if (!std::isfinite(t2)) {
        // dual step only, then drop constraint k
        for (int j = 0; j < q_; ++j) u_(j) -= t * r_(j);
        up += t;
        dropFromFactorization(k);
        continue;
      }
      x_ += t * z_;
      for (int j = 0; j < q_; ++j) u_(j) -= t * r_(j);
      up += t;
      if (t == t2) {
        if (!addToFactorization(normal_)) return false;
        active_.push_back(static_cast<int>(pc));
        u_(q_ - 1) = up;
        return true;
      }
      dropFromFactorization(k);
    }
  };

  for (Index i = 0; i < meq_; ++i) {
    normalOf(i, p);
    if (!addConstraint(i, true)) {
      out.status = QpStatus::Infeasible;
      out.iterations = iterations;
      return false;
    }
  }
  // Warm start: put the previous active inequalities on the face (from the problem's last face
  // when hot), then drop those with negative multipliers until the face optimum is dual feasible.
  if (warm && !warm->activeSet.empty()) {
    if (hot)
      hotStart(p, *warm);
    else
      for (int idx : warm->activeSet) {
        const Index c = meq_ + idx;
        if (idx < 0 || c >= m_ || q_ >= n_) continue;
        if (std::find(active_.begin(), active_.end(), static_cast<int>(c)) != active_.end()) continue;
        normalOf(c, p);
        if (addToFactorization(normal_)) active_.push_back(static_cast<int>(c));
      }
    for (;;) {
      facePoint();
      int worst = -1;
      double mostNeg = -1e-12;
      for (int j = 0; j < q_; ++j)
        if (active_[static_cast<size_t>(j)] >= meq_ && u_(j) < mostNeg) {
          mostNeg = u_(j);
          worst = j;
        }
      if (worst < 0) break;
      ++iterations;
      dropFromFactorization(worst);
    }
  }

  // Constraints whose tiny violation is only round-off on a degenerate face (no primal step can
  // reduce it and no dual step exists) are set aside; the final KKT check decides.
  auto isSkipped = [&](Index c) { return std::find(skipped_.begin(), skipped_.end(), c) != skipped_.end(); };
  auto ax = s_.segment(meq_, mIn);  // Ain x at the current point (the last pass: the returned x)
  for (;;) {
    if (iterations >= opt_.maxIterations) {
      out.status = QpStatus::IterationLimit;
      break;
    }
    if (timeUp()) {
      out.status = QpStatus::TimeLimit;
      break;
    }
    // the most violated inequality (slacks divided by the row norms are distances)
    Index pc = -1;
    double worst = 0.0;
    if (mIn > 0) {
      if (p.rowProduct)  // the caller's product through the rows' structure (every row)
        p.rowProduct->multiply(x_, s_.segment(meq_, p.Ain.rows()));
      else
        ax.noalias() = p.Ain.topRows(mIn) * x_;  // one column-major GEMV for all slacks
      const double txn = opt_.tolerance * x_.lpNorm<Eigen::Infinity>();
      auto dist = d2_.head(mIn);
      dist = (ax - p.bin.head(mIn)).cwiseProduct(invNorm_.head(mIn));  // > 0: violated by that distance
      for (Index i = 0; i < mIn; ++i) {
        const double di = dist(i);
        if (di > worst && di > thr_(i) + txn) {
          worst = di;
          pc = meq_ + i;
        }
      }
      if (pc >= 0 && !skipped_.empty() && isSkipped(pc)) {  // (rare: again without the rows set aside)
        pc = -1;
        worst = 0.0;
        for (Index i = 0; i < mIn; ++i) {
          const double di = dist(i);
          if (di > worst && di > thr_(i) + txn && !isSkipped(meq_ + i)) {
            worst = di;
            pc = meq_ + i;
          }
        }
      }
    }
    if (pc < 0) {
      out.status = QpStatus::Optimal;
      break;
    }
    normalOf(pc, p);
    if (!addConstraint(pc, false)) {
      if (-slack(pc) <= 1e3 * tol(pc) && skipped_.size() < skipped_.capacity()) {
        skipped_.push_back(pc);
        continue;
      }
      out.status = QpStatus::Infeasible;
      break;
    }
  }
  out.iterations = iterations;
  out.x = x_;
  tmp_.noalias() = p.H * x_;
  out.objective = 0.5 * x_.dot(tmp_) + p.g.dot(x_);
  out.lambdaEq.setZero(meq_);
  out.lambdaIn.setZero(p.bin.size());
  for (int j = 0; j < q_; ++j) {
    const int c = active_[static_cast<size_t>(j)];
    // H x + g = sum u_j n_j: equalities' multipliers are -u (for H x + g + Aeq' mu = 0)
    if (c < meq_)
      out.lambdaEq(c) = -u_(j) / rowNorm_(c);
    else {
      out.lambdaIn(c - meq_) = u_(j) / rowNorm_(c);
      out.activeSet.push_back(static_cast<int>(c - meq_));
    }
  }
  if (out.status == QpStatus::Optimal && kktResidual(p, out, mIn) > opt_.kktTolerance)
    out.status = QpStatus::NumericalFailure;
  if (face) {  // this solve's last face, for the next warm start (swapped: no copy of J or R)
    J_.swap(face->J);
    R_.swap(face->R);
    face->active.assign(active_.begin(), active_.end());
    face->q = q_;
    face->serial = out.status == QpStatus::NumericalFailure ? -1 : llt_->serial;  // (a face that just failed is not reused)
    face->reuses = reuses;
  }
  return hot;
}

double GoldfarbIdnani::kktResidual(const QpProblem& p, const QpSolution& out, Index mIn) {
  // The KKT conditions of solver::kktResidual, each scaled the same way, from what the method
  // already has: Ain x of the last pass (taken at the returned x) and the active rows, the only
  // ones with a nonzero multiplier -- no pass over the rows beyond that.
  // stationarity: H x + g + Aeq' mu + Ain' lambda = 0 (tmp_ holds H x)
  const double scale = 1.0 + p.g.lpNorm<Eigen::Infinity>() + tmp_.lpNorm<Eigen::Infinity>();
  r_ = tmp_ + p.g;
  double res = 0.0;
  for (Index i = 0; i < meq_; ++i) {
    r_.noalias() += out.lambdaEq(i) * p.Aeq.row(i).transpose();
    res = std::max(res, std::abs(p.beq(i) - p.Aeq.row(i).dot(x_)) / (1.0 + p.beq.lpNorm<Eigen::Infinity>()));
  }
  const double xNorm = x_.lpNorm<Eigen::Infinity>(), lamScale = 1.0 + out.lambdaIn.lpNorm<Eigen::Infinity>();
  for (int a : out.activeSet) {
    const double lam = out.lambdaIn(a);
    r_.noalias() += lam * p.Ain.row(a).transpose();
    const double slackA = p.bin(a) - s_(meq_ + a), rowScale = 1.0 + std::abs(p.bin(a)) + rowNorm_(meq_ + a) * xNorm;
    res = std::max(res, std::max(0.0, -lam));                                       // dual sign
    res = std::max(res, std::abs(lam * slackA) / (rowScale * lamScale));            // complementarity
  }
  for (Index i = 0; i < mIn; ++i) {  // primal (the padding rows beyond mIn hold for every x)
    const double excess = s_(meq_ + i) - p.bin(i);
    if (excess > 0) res = std::max(res, excess / (1.0 + std::abs(p.bin(i)) + rowNorm_(meq_ + i) * xNorm));
  }
  return std::max(res, r_.lpNorm<Eigen::Infinity>() / scale);
}

}  // namespace pcmpc::plugins
