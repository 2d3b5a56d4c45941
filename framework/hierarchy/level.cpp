#include "hierarchy/level.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <cmath>
#include <limits>

#include "control/condensing.hpp"
#include "solver/ocp_qp.hpp"
#include "model/checked_model.hpp"
#include "util/error.hpp"

namespace pcmpc::hierarchy {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
LevelStatus levelStatus(solver::QpStatus s) {
  switch (s) {
    case solver::QpStatus::Optimal: return LevelStatus::Solved;
    case solver::QpStatus::Infeasible: return LevelStatus::Infeasible;
    case solver::QpStatus::IterationLimit: return LevelStatus::IterationLimit;
    case solver::QpStatus::TimeLimit: return LevelStatus::TimeLimit;
    case solver::QpStatus::NumericalFailure: return LevelStatus::NumericalFailure;
  }
  return LevelStatus::NumericalFailure;
}
LevelStatus levelStatus(solver::NlpStatus s) {
  switch (s) {
    case solver::NlpStatus::Optimal: return LevelStatus::Solved;
    case solver::NlpStatus::OneIteration: return LevelStatus::OneIteration;
    case solver::NlpStatus::Infeasible: return LevelStatus::Infeasible;
    case solver::NlpStatus::IterationLimit: return LevelStatus::IterationLimit;
    case solver::NlpStatus::TimeLimit: return LevelStatus::TimeLimit;
    case solver::NlpStatus::Failed: return LevelStatus::NumericalFailure;
  }
  return LevelStatus::NumericalFailure;
}
}  // namespace

const char* toString(LevelStatus s) {
  switch (s) {
    case LevelStatus::Solved: return "optimal";
    case LevelStatus::OneIteration: return "one iteration";
    case LevelStatus::Infeasible: return "infeasible";
    case LevelStatus::IterationLimit: return "iteration limit";
    case LevelStatus::TimeLimit: return "time limit";
    case LevelStatus::DeadlineBeforeSolve: return "deadline before the solve";
    case LevelStatus::NumericalFailure: return "numerical failure";
    case LevelStatus::ModelFault: return "model fault";
  }
  return "?";
}

std::string LevelResult::describe() const {
  std::string t = toString(status);
  if (status == LevelStatus::ModelFault) t += ": " + fault;
  if (deadlineIterate) t += "; its last iterate (feasible, cheaper than the candidate) applied";
  if (oneIterationRefused) t += "; its rolled-out iterate violates a row, so the candidate is applied";
  return t;
}

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
// out += sign A x by plain column loops: a level's row blocks and dynamics are a few columns wide,
// where a general matrix-vector call costs more than its multiply-adds (DESIGN section 8)
template <int Sign>
inline void accumulateProduct(const MatrixXd& A, const double* x, double* out) {
  const Index r = A.rows(), c = A.cols();
  const double* a = A.data();
  for (Index j = 0; j < c; ++j, a += r) {
    const double xj = Sign * x[j];
    for (Index i = 0; i < r; ++i) out[i] += a[i] * xj;
  }
}
// whether a condensed level of this many rows is solved by constraint generation (row_screening)
inline bool screensRows(const LevelSpec& s, Index rows) { return s.rowScreening && rows > kScreenAboveRows; }
inline void addProduct(const MatrixXd& A, const double* x, double* out) { accumulateProduct<1>(A, x, out); }
inline void subProduct(const MatrixXd& A, const double* x, double* out) { accumulateProduct<-1>(A, x, out); }

// o_c (=, +=, -=) A s_c for c = 0 .. count-1: row blocks of one matrix on consecutive stages as one
// product, A (k x d, column-major) times the columns s_c (d apart in src) into o_c (k apart in o).
// D: d when it is small (the compiler then unrolls the inner sum), 0 otherwise.
enum class Into { Set, Add, Sub };
template <int D, Into Op>
void runProductD(const double* __restrict A, Index k, Index d, const double* __restrict src, int count, double* __restrict o) {
  if (D > 0) d = D;
  for (int c = 0; c < count; ++c, src += d, o += k)
    for (Index i = 0; i < k; ++i) {
      double acc = A[i] * src[0];
      for (Index j = 1; j < d; ++j) acc += A[i + k * j] * src[j];
      if (Op == Into::Set) o[i] = acc;
      else if (Op == Into::Add) o[i] += acc;
      else o[i] -= acc;
    }
}
template <Into Op>
void runProduct(const MatrixXd& A, const double* src, int count, double* o) {
  const Index k = A.rows(), d = A.cols();
  if (k == 0 || d == 0 || count <= 0) return;
  switch (d) {
    case 1: runProductD<1, Op>(A.data(), k, d, src, count, o); break;
    case 2: runProductD<2, Op>(A.data(), k, d, src, count, o); break;
    case 3: runProductD<3, Op>(A.data(), k, d, src, count, o); break;
    case 4: runProductD<4, Op>(A.data(), k, d, src, count, o); break;
    default: runProductD<0, Op>(A.data(), k, d, src, count, o); break;
  }
}
}  // namespace

// Multiple-shooting form of one request: y = [z_0; ...; z_N; w_0; ...; w_{nb-1}],
// v_i = Kp z_i + w_blk(i) + o_i, linear rows C y <= d, cost 1/2 y'Hy + g'y.
struct Level::Structure {
  int N = 0, nb = 0;
  Index n = 0, m = 0, ny = 0;
  std::vector<int> blk;
  MatrixXd Kp, o;
  VectorXd fixedZ0;  ///< z_0 = fixedZ0 (LevelRequest::fixInitialState), empty otherwise
  // Each block of rows touches one z_i (zi >= 0) or one input block (wb >= 0): A (.) <= b. A is
  // one of the design's matrices (not copied); every block's b is a segment of bAll.
  struct Rows {
    int zi, wb;
    const MatrixXd* Ap;
    Index off;
    const MatrixXd& A() const { return *Ap; }
  };
  std::vector<Rows> rows;
  VectorXd bAll;
  Index usedRows = 0;
  Index numRows() const { return usedRows; }
  Eigen::VectorBlock<const VectorXd> b(const Rows& r) const { return bAll.segment(r.off, r.Ap->rows()); }
  // appends a block: its rows' right-hand side is written by the caller into the returned segment
  Eigen::VectorBlock<VectorXd> add(int zi, int wb, const MatrixXd& A) {
    rows.push_back({zi, wb, &A, usedRows});
    usedRows += A.rows();
    return bAll.segment(usedRows - A.rows(), A.rows());
  }
  mutable VectorXd w, t1, tv;  ///< scratch of rowsViolation (a plan's block inputs, every row's A (.) - b, one stage's input)
  MatrixXd Sv, SvR;        ///< scratch of the NLP's cost (v = Sv y + sv)
  VectorXd sv;
  MatrixXd C;  ///< dense rows over y (assembled for the NLP and the checks)
  VectorXd d;
  MatrixXd H;
  VectorXd g;
  Index zCol(int i) const { return n * i; }
  Index wCol(int b) const { return n * (N + 1) + m * b; }
};

namespace {
// out (+=, -=) A_j x_j for every row block of a structure, at its place in bAll's numbering: x_j
// the block's stage column of z (n apart) or input block of w (m apart); blocks on an absent
// source (nullptr) are skipped. Consecutive blocks of one matrix on consecutive stages (or input
// blocks) are one run product.
// f(block, count) for each run of blocks rows[j .. j+count-1]: one matrix on consecutive stages
// (or input blocks) at contiguous rows
template <class F>
void forEachRun(const std::vector<Level::Structure::Rows>& rows, F&& f) {
  for (size_t j = 0; j < rows.size();) {
    const auto& r = rows[j];
    const bool onState = r.zi >= 0;
    const int at = onState ? r.zi : r.wb;
    const Index k = r.A().rows();
    int count = 1;
    while (j + count < rows.size()) {
      const auto& q = rows[j + count];
      if (q.Ap != r.Ap || (q.zi >= 0) != onState || (onState ? q.zi : q.wb) != at + count || q.off != r.off + count * k) break;
      ++count;
    }
    f(r, count);
    j += static_cast<size_t>(count);
  }
}
template <Into Op>
void blocksProduct(const Level::Structure& st, const double* z, const double* w, double* out) {
  forEachRun(st.rows, [&](const Level::Structure::Rows& r, int count) {
    const bool onState = r.zi >= 0;
    const double* src = onState ? z : w;
    if (src) runProduct<Op>(r.A(), src + (onState ? st.n : st.m) * (onState ? r.zi : r.wb), count, out + r.off);
  });
}
}  // namespace

Level::Level(LevelSpec spec) : spec_(std::move(spec)) {
  static std::atomic<std::uint64_t> designs{0};
  spec_.designId = ++designs;  // a new design (copies of this Level share it, and its set-ups)
  // Every row of the level's problems in distance units (unit-norm facets): the solvers'
  // feasibility tolerances then mean what the tube and constraint checks measure (a facet with a
  // small normal would let a solver's accepted residual exceed the check's tolerance).
  spec_.tube.polytope = spec_.tube.polytope.normalized();
  spec_.X = spec_.X.normalized();
  spec_.V = spec_.V.normalized();
  if (spec_.terminal) spec_.terminal = spec_.terminal->normalized();
  negTubeH_ = -spec_.tube.polytope.H();
  const auto eb = spec_.tube.polytope.boundingBox();
  spec_.tubeHalfWidths = eb.first.cwiseAbs().cwiseMax(eb.second.cwiseAbs());
  const auto vb = spec_.V.boundingBox();
  spec_.vLower = vb.first;
  spec_.vUpper = vb.second;
  if (spec_.linear && !spec_.qp) throw Error(spec_.name + ": a linear level needs a qp_solver plugin");
  if (!spec_.linear && !spec_.nlp) throw Error(spec_.name + ": a nonlinear level needs an nlp_solver plugin");
}

Level Level::replica() const {
  Level copy(*this);  // workspaces are not copied (see Workspace)
  if (spec_.qp) {
    if (!spec_.makeQp) throw Error(spec_.name + ": its QP solver cannot be replicated for another thread (no factory)");
    copy.spec_.qp = spec_.makeQp();
  }
  if (spec_.qpLarge) {
    if (!spec_.makeQpLarge) throw Error(spec_.name + ": its QP solver cannot be replicated for another thread (no factory)");
    copy.spec_.qpLarge = spec_.makeQpLarge();
  }
  if (spec_.nlp) {
    if (!spec_.makeNlp) throw Error(spec_.name + ": its NLP solver cannot be replicated for another thread (no factory)");
    copy.spec_.nlp = spec_.makeNlp();
  }
  copy.reset();
  return copy;
}

void Level::ancillaryInput(const Eigen::Ref<const VectorXd>& v, const VectorXd& x, const Eigen::Ref<const VectorXd>& z,
                           VectorXd& u) {
  scratchAnc_ = x - z;
  u = v;
  u.noalias() += spec_.K * scratchAnc_;  // paper eq. (ancillary): u = v + K (x - z)
  if (!spec_.compensate) return;
  // matched compensation: - B^+ (g(x) - g(z)) with g(y) = f(y, 0) - Ac y (into buffers)
  model::ModelData& d = ancillary_.get(*spec_.model);
  scratchZeroU_.setZero(v.size());
  spec_.model->calc(d, x, scratchZeroU_);
  scratchDg_ = d.xnext;
  scratchDg_.noalias() -= spec_.Ac * x;
  scratchZc_ = z;
  spec_.model->calc(d, scratchZc_, scratchZeroU_);
  scratchDg_ -= d.xnext;
  scratchDg_.noalias() += spec_.Ac * scratchZc_;
  u.noalias() -= spec_.Bpinv * scratchDg_;
}

VectorXd Level::ancillaryInput(const VectorXd& v, const VectorXd& x, const VectorXd& z) {
  VectorXd u = v + spec_.K * (x - z);  // paper eq. (ancillary): u = v + K (x - z)
  if (!spec_.compensate) return u;
  // matched compensation: - B^+ (g(x) - g(z)) with g(y) = f(y, 0) - Ac y
  model::ModelData& d = ancillary_.get(*spec_.model);
  const VectorXd zero = VectorXd::Zero(v.size());
  spec_.model->calc(d, x, zero);
  VectorXd dg = d.xnext - spec_.Ac * x;
  spec_.model->calc(d, z, zero);
  dg -= d.xnext - spec_.Ac * z;
  u -= spec_.Bpinv * dg;
  return u;
}

Level::Structure Level::build(const LevelRequest& req, bool dense) const {
  Structure st;
  build(req, dense, st);
  return st;
}

void Level::build(const LevelRequest& req, bool dense, Structure& st) const {
  const LevelSpec& s = spec_;
  st.N = s.horizon;
  st.n = s.model->nx();
  st.m = s.model->nu();
  control::blockPattern(st.N, s.blocking, req.k, st.blk);  // blocks anchored to absolute time
  st.nb = st.blk.back() + 1;
  st.ny = st.n * (st.N + 1) + st.m * st.nb;
  const Index n = st.n, m = st.m;
  const int N = st.N;
  const bool underParent = req.parent != nullptr;
  if (underParent)
    st.Kp = req.parentSpec->K;
  else
    st.Kp.setZero(m, n);
  st.o.setZero(m, N);
  st.fixedZ0.resize(0);
  st.rows.clear();
  st.usedRows = 0;
  if (underParent) {
    if (!req.parent->covers(req.k, N))
      throw Error(s.name + ": the parent's plan (times " + std::to_string(req.parent->k0) + ".." +
                  std::to_string(req.parent->lastState()) + ") does not cover times " + std::to_string(req.k) + ".." +
                  std::to_string(req.k + N) + "; update_every must be below N_parent - N_child");
    for (int i = 0; i < N; ++i) {  // paper eq. (input_increment): v = v^P + K_P (z - z^P) + dv
      st.o.col(i) = req.parent->input(req.k + i);
      subProduct(st.Kp, req.parent->state(req.k + i).data(), st.o.col(i).data());
    }
  }
  // ---- linear constraint rows
  const sets::Polytope& E = s.tube.polytope;
  const int firstX = s.initialStateInX ? 0 : 1;
  {  // every block's size is known: one right-hand side vector
    Index total = req.fixInitialState ? 0 : E.numConstraints();
    total += (N + 1 - firstX) * s.X.numConstraints();
    if (underParent)
      total += N * req.parentSpec->V.numConstraints() + (N + 1) * req.parentSpec->tube.polytope.numConstraints();
    else
      total += st.nb * s.V.numConstraints() + (s.terminal ? s.terminal->numConstraints() : 0);
    if (st.bAll.size() < total) st.bAll.resize(total);  // grows only: phases differ in their input rows
    st.rows.reserve(static_cast<size_t>(3 * N + 4));
  }
  if (req.fixInitialState) {
    if (!s.linear) throw Error(s.name + ": a fixed initial state (asynchronous Parent) needs a linear level");
    st.fixedZ0 = req.anchor;  // DESIGN section 8: z^P_0 := z^{P,old}_{k+d} (an equality of the QP)
  } else {
    // paper eqs. (initi2)/(initi): anchor in {z_0} (+) E  <=>  -H_E z_0 <= h_E - H_E anchor
    auto b = st.add(0, -1, negTubeH_);
    b = E.h();
    if (req.tubeInflation > 0 && !underParent) b *= 1.0 + req.tubeInflation;  // the top level's fallback (LevelRequest)
    subProduct(E.H(), req.anchor.data(), b.data());
  }
  // paper eq. (state): z_i in X_l for i = 1..N (and i = 0 for a tube with a sampled model-error bound)
  for (int i = firstX; i <= N; ++i) st.add(i, -1, s.X.H()) = s.X.h();
  if (underParent) {
    // paper eq. (child_nominal_input): v^P_i + dv_i in V_P
    // (the parent's inputs and states at k.. are consecutive columns of its plan: one run product each)
    const sets::Polytope& VP = req.parentSpec->V;
    const Index vpOff = st.usedRows;
    for (int i = 0; i < N; ++i) st.add(-1, st.blk[static_cast<size_t>(i)], VP.H()) = VP.h();
    runProduct<Into::Sub>(VP.H(), req.parent->input(req.k).data(), N, st.bAll.data() + vpOff);
    // paper eq. (state2): z_j in {z^P_j} (+) E_P for j = 0..N
    const sets::Polytope& EP = req.parentSpec->tube.polytope;
    const Index epOff = st.usedRows;
    const double grow = 1.0 + std::max(0.0, req.tubeInflation);  // 1: the paper's corridor (LevelRequest::tubeInflation)
    for (int j = 0; j <= N; ++j) st.add(j, -1, EP.H()) = grow * EP.h();
    runProduct<Into::Add>(EP.H(), req.parent->state(req.k).data(), N + 1, st.bAll.data() + epOff);
  } else {
    // paper eq. (input): v in V_l, one input per block
    for (int b = 0; b < st.nb; ++b) st.add(-1, b, s.V.H()) = s.V.h();
    // paper eq. (ter): z_N in Z^f
    if (!s.terminal) throw Error(s.name + ": the level is the top but has no terminal set");
    st.add(N, -1, s.terminal->H()) = s.terminal->h();
  }
  if (dense) {
    st.C.setZero(st.numRows(), st.ny);
    st.d.resize(st.numRows());
    Index r = 0;
    for (const auto& blk : st.rows) {
      const Index k = blk.A().rows();
      if (blk.zi >= 0)
        st.C.block(r, st.zCol(blk.zi), k, n) = blk.A();
      else
        st.C.block(r, st.wCol(blk.wb), k, m) = blk.A();
      st.d.segment(r, k) = st.b(blk);
      r += k;
    }
  }
  if (!dense) return;  // the QP path condenses the cost itself
  // ---- cost, paper eq. (cost_fun2): sum |z_i - r|_Q^2 + |v_i - v_ss|_R^2 + |z_N - r|_P^2
  MatrixXd& Sv = st.Sv;  // the structure's buffers: no allocation once they have the sizes
  VectorXd& sv = st.sv;
  Sv.setZero(m * N, st.ny);
  sv.resize(m * N);
  for (int i = 0; i < N; ++i) {
    Sv.block(m * i, st.zCol(i), m, n) = st.Kp;
    Sv.block(m * i, st.wCol(st.blk[static_cast<size_t>(i)]), m, m) += MatrixXd::Identity(m, m);
    sv.segment(m * i, m) = st.o.col(i) - s.vss;
  }
  st.H.setZero(st.ny, st.ny);
  st.g.setZero(st.ny);
  for (int i = 0; i <= N; ++i) {
    const MatrixXd& W = i < N ? s.Q : s.P;
    st.H.block(st.zCol(i), st.zCol(i), n, n) += 2 * W;
    st.g.segment(st.zCol(i), n).noalias() -= 2 * W * s.target;
  }
  st.SvR.resize(st.ny, m);
  for (int i = 0; i < N; ++i) {
    const auto rowsI = Sv.middleRows(m * i, m);
    st.SvR.noalias() = 2 * rowsI.transpose() * s.R;
    st.H.noalias() += st.SvR * rowsI;
    st.g.noalias() += st.SvR * sv.segment(m * i, m);
  }
}

Plan Level::warmStart(const LevelRequest& req) const {
  Plan p;
  warmStart(req, p);
  return p;
}

void Level::warmStart(const LevelRequest& req, Plan& p) const { warmStartWith(req, p, spec_.linear && spec_.A.size() > 0); }

void Level::warmStartWith(const LevelRequest& req, Plan& p, bool fast) const {
  const LevelSpec& s = spec_;
  const int N = s.horizon;
  const Index n = s.model->nx(), m = s.model->nu();
  p.k0 = req.k;
  p.z.resize(n, N + 1);
  p.v.resize(m, N);
  model::ModelData* data = &warm_.get(*s.model);
  if (req.warmStartState.size() == n && !req.fixInitialState)
    p.z.col(0) = req.warmStartState;
  else
    p.z.col(0) = req.anchor;
  VectorXd& zi = scratchZ_;   // size n
  VectorXd& en = scratchEn_;  // size n
  VectorXd& vi = scratchV_;   // size m
  VectorXd& dv = scratchDv_;  // size m
  for (int i = 0; i < N; ++i) {
    const long t = req.k + i;
    zi = p.z.col(i);
    if (req.parent) {
      // Theorem 2: the parent's ancillary law, v = v^P + K_P (z - z^P)
      en = zi - req.parent->state(t);
      vi = req.parent->input(t);
      vi.noalias() += req.parentSpec->K * en;
    } else if (req.previous && req.previous->valid() && t >= req.previous->k0 && t < req.previous->lastState()) {
      vi = req.previous->input(t);  // shifted previous plan
    } else {
      // terminal law beyond the previous plan, kept inside V along the ray from v_ss
      en = zi - s.target;
      dv.noalias() = s.Kf * en;
      double alpha = 1.0;
      for (Index r = 0; r < s.V.numConstraints(); ++r) {
        const double rate = s.V.H().row(r).dot(dv);
        if (rate > 1e-15) alpha = std::min(alpha, std::max(0.0, (s.V.h()(r) - s.V.H().row(r).dot(s.vss)) / rate));
      }
      vi = s.vss + alpha * dv;
    }
    p.v.col(i) = vi;
    if (fast) {  // a linear level's model is z+ = A z + B v (its structure): no virtual call per step
      p.z.col(i + 1).setZero();
      addProduct(s.A, zi.data(), p.z.col(i + 1).data());
      addProduct(s.B, vi.data(), p.z.col(i + 1).data());
    } else {
      s.model->calc(*data, zi, vi);
      p.z.col(i + 1) = data->xnext;
    }
  }
  // the model's own checks (a non-finite state is a model fault) where the fast path skipped them
  if (fast && !(p.z.allFinite() && p.v.allFinite())) warmStartWith(req, p, false);
}

namespace {
// w of a plan: v - Kp z - o at each block's first step (into w).
void blockInputs(const Level::Structure& st, const Plan& p, VectorXd& w) {
  if (w.size() < st.m * st.nb) w.resize(st.m * st.nb);  // grows only (phases differ in blocks): the head
  auto fromStep = [&](int b, int first) {  // block b's input from its first step
    w.segment(st.m * b, st.m) = p.v.col(first) - st.o.col(first);
    subProduct(st.Kp, p.z.col(first).data(), w.data() + st.m * b);
  };
  // control::blockPattern's blocks start in order along the horizon: one pass finds every first step
  int next = 0;
  for (int i = 0; i < st.N && next < st.nb; ++i)
    if (st.blk[static_cast<size_t>(i)] == next) fromStep(next++, i);
  if (next < st.nb) throw Error("Level: the input blocks do not start in order along the horizon");
}
// Largest violation of the structured rows, and of the block parametrisation, by a plan (the
// structure's scratch vectors: no allocation once they have the sizes). Leaves every row's
// A (.) - b at the plan in st.t1's head (bAll's numbering).
double rowsViolation(const Level::Structure& st, const Plan& p) {
  VectorXd& w = st.w;
  VectorXd& t = st.t1;
  blockInputs(st, p, w);
  if (st.tv.size() != st.m) st.tv.resize(st.m);
  double viol = -kInf;
  // every block's rows at its place in bAll's numbering, then one pass for max (A (.) - b)
  const Index used = st.numRows();
  if (t.size() < used) t.resize(used);  // grows only: the head
  if (used > 0) {
    auto lhs = t.head(used);
    lhs = -st.bAll.head(used);
    blocksProduct<Into::Add>(st, p.z.data(), w.data(), lhs.data());  // (p.z: one column per stage)
    viol = lhs.maxCoeff();
  }
  for (int i = 0; i < st.N; ++i) {
    VectorXd& vi = st.tv;
    vi = w.segment(st.m * st.blk[static_cast<size_t>(i)], st.m) + st.o.col(i) - p.v.col(i);
    addProduct(st.Kp, p.z.col(i).data(), vi.data());
    viol = std::max(viol, vi.lpNorm<Eigen::Infinity>() - 1e-9);
  }
  if (st.fixedZ0.size())
    viol = std::max(viol, (p.z.col(0) - st.fixedZ0).lpNorm<Eigen::Infinity>() - 1e-9 * (1.0 + st.fixedZ0.lpNorm<Eigen::Infinity>()));
  return viol;
}
}  // namespace

double Level::violation(const LevelRequest& req, const Plan& plan) const { return rowsViolation(build(req, false), plan); }

// paper eq. (cost_fun): sum_i |z_i - r|_Q^2 + |v_i - v_ss|_R^2 + |z_N - r|_P^2
double Level::planCost(const Plan& p) const {
  double f = 0.0;
  for (Index i = 0; i < p.v.cols(); ++i) {
    const VectorXd e = p.z.col(i) - spec_.target, dv = p.v.col(i) - spec_.vss;
    f += e.dot(spec_.Q * e) + dv.dot(spec_.R * dv);
  }
  const VectorXd e = p.z.col(p.z.cols() - 1) - spec_.target;
  return f + e.dot(spec_.P * e);
}

namespace {

// The nonlinear level's NLP over y: dynamics z_{i+1} = f(z_i, v_i) as equalities, then C y <= d.
class LevelNlp final : public solver::NlpProblem {
 public:
  LevelNlp(const Level::Structure& st, const model::Model& m, model::ModelData& data, model::ModelData& dataFd)
      : st_(st), model_(m), data_(&data), dataFd_(&dataFd), key_(st.n + st.m, st.N), next_(st.n, st.N),
        fx_(st.n, st.n * st.N), fu_(st.n, st.m * st.N), have_(static_cast<size_t>(st.N), 0) {}
  Index numVariables() const override { return st_.ny; }
  Index numConstraints() const override { return st_.n * st_.N + st_.C.rows(); }
  void bounds(VectorXd& xl, VectorXd& xu, VectorXd& gl, VectorXd& gu) const override {
    xl = VectorXd::Constant(st_.ny, -kInf);
    xu = VectorXd::Constant(st_.ny, kInf);
    gl.resize(numConstraints());
    gu.resize(numConstraints());
    gl.head(st_.n * st_.N).setZero();
    gu.head(st_.n * st_.N).setZero();
    gl.tail(st_.C.rows()).setConstant(-kInf);
    gu.tail(st_.C.rows()) = st_.d;
  }
  double objective(const VectorXd& y) const override {
    hy_.noalias() = st_.H * y;
    return 0.5 * y.dot(hy_) + st_.g.dot(y);
  }
  void gradient(const VectorXd& y, VectorXd& grad) const override {
    grad.noalias() = st_.H * y;
    grad += st_.g;
  }
  VectorXd input(const VectorXd& y, int i) const {
    VectorXd v(st_.m);
    input(y, i, v);
    return v;
  }
  void input(const VectorXd& y, int i, VectorXd& v) const {  // v_i = Kp z_i + w_blk(i) + o_i, into v
    v = y.segment(st_.wCol(st_.blk[static_cast<size_t>(i)]), st_.m) + st_.o.col(i);
    v.noalias() += st_.Kp * y.segment(st_.zCol(i), st_.n);
  }
  void constraints(const VectorXd& y, VectorXd& c) const override {
    c.resize(numConstraints());
    for (int i = 0; i < st_.N; ++i)  // paper eq. (model2): z_{i+1} = f(z_i, v_i)
      c.segment(st_.n * i, st_.n) = y.segment(st_.zCol(i + 1), st_.n) - stage(y, i, false);
    c.tail(st_.C.rows()).noalias() = st_.C * y;
  }
  void jacobian(const VectorXd& y, MatrixXd& J) const override {
    J.setZero(numConstraints(), st_.ny);
    const Index n = st_.n, m = st_.m;
    for (int i = 0; i < st_.N; ++i) {
      stage(y, i, true);
      const Index r = n * i;
      const auto Fx = fx_.middleCols(n * i, n);
      const auto Fu = fu_.middleCols(m * i, m);
      J.block(r, st_.zCol(i + 1), n, n).setIdentity();
      J.block(r, st_.zCol(i), n, n) = -Fx;
      J.block(r, st_.zCol(i), n, n).noalias() -= Fu * st_.Kp;
      J.block(r, st_.wCol(st_.blk[static_cast<size_t>(i)]), n, m) -= Fu;
    }
    J.bottomRows(st_.C.rows()) = st_.C;
  }
  void forget() { std::fill(have_.begin(), have_.end(), 0); }
  // Gauss-Newton: the (constant) Hessian of the quadratic cost.
  bool gaussNewtonHessian(const VectorXd&, MatrixXd& Hess) const override {
    Hess = st_.H;
    return true;
  }
  // Hessian of the Lagrangian: the cost's (constant) plus -lambda_i' f's second derivatives,
  // by central differences of the model's exact first derivatives.
  bool hessian(const VectorXd& y, double sigma, const VectorXd& lambda, MatrixXd& Hess) const override {
    Hess = sigma * st_.H;
    const Index n = st_.n, m = st_.m;
    MatrixXd Hzv(n + m, n + m);
    for (int i = 0; i < st_.N; ++i) {
      const VectorXd lam = lambda.segment(n * i, n);
      if (lam.lpNorm<Eigen::Infinity>() == 0.0) continue;
      VectorXd zv(n + m);
      zv << y.segment(st_.zCol(i), n), input(y, i);
      for (Index j = 0; j < n + m; ++j) {
        const double h = 1e-5 * std::max(1.0, std::abs(zv(j)));
        VectorXd a = zv, b = zv;
        a(j) += h;
        b(j) -= h;
        model_.calcDiff(*dataFd_, a.head(n), a.tail(m));
        VectorXd ga(n + m);
        ga << dataFd_->Fx.transpose() * lam, dataFd_->Fu.transpose() * lam;
        model_.calcDiff(*dataFd_, b.head(n), b.tail(m));
        VectorXd gb(n + m);
        gb << dataFd_->Fx.transpose() * lam, dataFd_->Fu.transpose() * lam;
        Hzv.col(j) = (ga - gb) / (2 * h);
      }
      Hzv = 0.5 * (Hzv + Hzv.transpose()).eval();
      // (z, v) -> (z_i, w_b): v = Kp z + w + o
      MatrixXd T = MatrixXd::Zero(n + m, n + m);
      T.topLeftCorner(n, n).setIdentity();
      T.bottomLeftCorner(m, n) = st_.Kp;
      T.bottomRightCorner(m, m).setIdentity();
      const MatrixXd Hzw = -(T.transpose() * Hzv * T);  // constraint is z_{i+1} - f
      const Index zc = st_.zCol(i), wc = st_.wCol(st_.blk[static_cast<size_t>(i)]);
      Hess.block(zc, zc, n, n) += Hzw.topLeftCorner(n, n);
      Hess.block(zc, wc, n, m) += Hzw.topRightCorner(n, m);
      Hess.block(wc, zc, m, n) += Hzw.bottomLeftCorner(m, n);
      Hess.block(wc, wc, m, m) += Hzw.bottomRightCorner(m, m);
    }
    return true;
  }

 private:
  // f(z_i, v_i) of stage i at y, and with derivatives its Fx, Fu (in fx_, fu_): evaluated once per
  // point. Solvers ask for constraints and Jacobian at the same y (SQP: the line search's accepted
  // point is the next iterate; Ipopt: eval_g then eval_jac_g), and each evaluation of a continuous
  // model is an integration.
  Eigen::Ref<const VectorXd> stage(const VectorXd& y, int i, bool diff) const {
    const Index n = st_.n, m = st_.m;
    const size_t si = static_cast<size_t>(i);
    auto key = key_.col(i);
    VectorXd& z = zBuf_;  // the model takes whole vectors: copied into buffers, not temporaries
    VectorXd& v = vBuf_;
    z = y.segment(st_.zCol(i), n);
    input(y, i, v);
    const bool same = have_[si] && key.head(n) == z && key.tail(m) == v;
    if (same && (have_[si] == 2 || !diff)) return next_.col(i);
    if (diff)
      model_.calcDiff(*data_, z, v);
    else
      model_.calc(*data_, z, v);
    key << z, v;
    next_.col(i) = data_->xnext;
    if (diff) {
      fx_.middleCols(n * i, n) = data_->Fx;
      fu_.middleCols(m * i, m) = data_->Fu;
    }
    have_[si] = diff ? 2 : 1;
    return next_.col(i);
  }

  const Level::Structure& st_;
  const model::Model& model_;
  model::ModelData* data_;  // the Level's workspaces (reused across solves)
  model::ModelData* dataFd_;
  // per-stage evaluation cache: key (z_i, v_i), f, Fx, Fu; have_ 0 none, 1 value, 2 value and derivatives
  mutable MatrixXd key_, next_, fx_, fu_;
  mutable VectorXd zBuf_, vBuf_, hy_;
  mutable std::vector<char> have_;
};

}  // namespace

namespace {
// The linear level's problem in stage form for a structure-exploiting solver (no condensing):
// stage i holds z_i and, inside a block, a hold state h_i = w_blk(i); the block's first stage has
// the input u_i = w_blk(i). Applied input a_i = u_i or h_i; v_i = Kp z_i + a_i + o_i and
// z_{i+1} = (A + B Kp) z_i + B a_i + B o_i (paper eq. input_increment under a parent).
solver::OcpQp stageQp(const Level::Structure& st, const LevelSpec& s, const Plan& warm, solver::OcpWarmStart& ws) {
  const int N = st.N;
  const Index n = st.n, m = st.m;
  std::vector<char> hasU(static_cast<size_t>(N + 1), 0), hasH(static_cast<size_t>(N + 1), 0);
  for (int i = 0; i < N; ++i) {
    const size_t si = static_cast<size_t>(i);
    hasU[si] = i == 0 || st.blk[si] != st.blk[si - 1];
    hasH[si] = !hasU[si];
  }
  auto nx = [&](int i) { return n + (hasH[static_cast<size_t>(i)] ? m : 0); };
  const MatrixXd Ac = s.A + s.B * st.Kp;
  // paper eq. (cost_fun): |z_i - r|_Q^2 + |v_i - v_ss|_R^2 over (z_i, a_i), times 2 (1/2 y'Hy)
  const MatrixXd Qzz = 2 * (s.Q + st.Kp.transpose() * s.R * st.Kp), Qaz = 2 * s.R * st.Kp, Qaa = 2 * s.R;
  // the row blocks of each stage, in st.rows' order (one pass: linear in the horizon)
  std::vector<int> firstOfBlock(static_cast<size_t>(st.nb), -1);
  for (int i = 0; i < N; ++i)
    if (hasU[static_cast<size_t>(i)]) firstOfBlock[static_cast<size_t>(st.blk[static_cast<size_t>(i)])] = i;
  std::vector<std::vector<int>> rowsOf(static_cast<size_t>(N + 1));
  for (size_t j = 0; j < st.rows.size(); ++j) {
    const auto& r = st.rows[j];
    const int stage = r.zi >= 0 ? r.zi : (r.wb >= 0 && r.wb < st.nb ? firstOfBlock[static_cast<size_t>(r.wb)] : -1);
    if (stage >= 0 && stage <= N) rowsOf[static_cast<size_t>(stage)].push_back(static_cast<int>(j));
  }
  solver::OcpQp p;
  p.stages.resize(static_cast<size_t>(N + 1));
  ws.x.resize(static_cast<size_t>(N + 1));
  ws.u.resize(static_cast<size_t>(N + 1));
  for (int i = 0; i <= N; ++i) {
    solver::OcpStage& g = p.stages[static_cast<size_t>(i)];
    const Index nxi = nx(i), nui = hasU[static_cast<size_t>(i)] ? m : 0;
    VectorXd wb;
    if (i < N) wb = warm.v.col(i) - st.Kp * warm.z.col(i) - st.o.col(i);
    ws.x[static_cast<size_t>(i)].resize(nxi);
    ws.x[static_cast<size_t>(i)].head(n) = warm.z.col(i);
    if (nxi > n) ws.x[static_cast<size_t>(i)].tail(m) = wb;
    ws.u[static_cast<size_t>(i)] = nui ? wb : VectorXd();
    if (i == N) {  // paper eq. (cost_fun): terminal |z_N - r|_P^2
      g.Q = 2 * s.P;
      g.q = -2 * s.P * s.target;
      g.R.resize(0, 0);
      g.S.resize(0, n);
      g.r.resize(0);
    } else {
      const VectorXd dv = st.o.col(i) - s.vss;
      const VectorXd qz = 2 * (-s.Q * s.target + st.Kp.transpose() * s.R * dv), qa = 2 * s.R * dv;
      g.Q = MatrixXd::Zero(nxi, nxi);
      g.Q.topLeftCorner(n, n) = Qzz;
      g.q.resize(nxi);
      g.q.head(n) = qz;
      if (nui) {
        g.R = Qaa;
        g.S = Qaz;
        g.r = qa;
      } else {
        g.Q.bottomLeftCorner(m, n) = Qaz;
        g.Q.topRightCorner(n, m) = Qaz.transpose();
        g.Q.bottomRightCorner(m, m) = Qaa;
        g.q.tail(m) = qa;
        g.R.resize(0, 0);
        g.S.resize(0, nxi);
        g.r.resize(0);
      }
      // z_{i+1} = Ac z_i + B a_i + B o_i; h_{i+1} = a_i inside a block
      const Index nx1 = nx(i + 1);
      g.A = MatrixXd::Zero(nx1, nxi);
      g.B = MatrixXd::Zero(nx1, nui);
      g.A.topLeftCorner(n, n) = Ac;
      if (nui)
        g.B.topRows(n) = s.B;
      else
        g.A.block(0, n, n, m) = s.B;
      if (nx1 > n) {
        if (nui)
          g.B.bottomRows(m).setIdentity();
        else
          g.A.block(n, n, m, m).setIdentity();
      }
      g.b = VectorXd::Zero(nx1);
      g.b.head(n) = s.B * st.o.col(i);
    }
    // rows of this stage: on z_i, and on w_b at its block's first stage
    const std::vector<int>& mine = rowsOf[static_cast<size_t>(i)];
    Index nc = 0;
    for (int j : mine) nc += st.rows[static_cast<size_t>(j)].A().rows();
    g.C = MatrixXd::Zero(nc, nxi);
    g.D = MatrixXd::Zero(nc, nui);
    g.d.resize(nc);
    Index k = 0;
    for (int j : mine) {
      const auto& r = st.rows[static_cast<size_t>(j)];
      const Index kr = r.A().rows();
      if (r.zi == i)
        g.C.block(k, 0, kr, n) = r.A();
      else
        g.D.middleRows(k, kr) = r.A();
      g.d.segment(k, kr) = st.b(r);
      k += kr;
    }
  }
  return p;
}
// Constraint generation on the condensed QP (exact): the dense solver sees a working set of rows,
// every row is then checked on the predicted trajectory block by block (k x n per block instead of
// k x nc), and the most violated row of each block joins, until no row is violated. An optimum of
// the relaxation that satisfies every row is the optimum of the whole problem; an infeasible
// relaxation makes the whole problem infeasible. A level's corridor repeats a many-faceted tube
// at each predicted step, of which only a few facets bind.
solver::QpSolution solveScreened(const Level::Structure& st, const MatrixXd& T, const VectorXd& psi, const Plan& warm,
                                 solver::QpSolver& qpSolver, solver::QpProblem& qp, std::vector<Index>& lastActive,
                                 Index& kept, const std::function<double()>& budget) {
  constexpr int kMaxRounds = 50;
  const Index n = st.n, m = st.m, nc = T.cols();
  const Index total = st.numRows();
  std::vector<Index> start(st.rows.size() + 1, 0), blockOf(static_cast<size_t>(total));
  for (size_t j = 0; j < st.rows.size(); ++j) {
    start[j + 1] = start[j] + st.rows[j].A().rows();
    for (Index g = start[j]; g < start[j + 1]; ++g) blockOf[static_cast<size_t>(g)] = static_cast<Index>(j);
  }
  std::vector<char> in(static_cast<size_t>(total), 0);
  std::vector<Index> work;  // all rows' numbering, in the order of qp's rows
  std::vector<int> position(static_cast<size_t>(total), -1);  // a row's index in the working set
  auto add = [&](Index g) {
    if (in[static_cast<size_t>(g)]) return;
    in[static_cast<size_t>(g)] = 1;
    position[static_cast<size_t>(g)] = static_cast<int>(work.size());
    work.push_back(g);
  };
  // the initial-state set and the input rows (few), then the previous solve's active rows
  for (size_t j = 0; j < st.rows.size(); ++j)
    if (st.rows[j].zi <= 0)
      for (Index g = start[j]; g < start[j + 1]; ++g) add(g);
  solver::QpWarmStart ws;
  for (Index g : lastActive)
    if (g < total) {
      add(g);  // (an initial-state or input row is in already: its own position)
      ws.activeSet.push_back(position[static_cast<size_t>(g)]);
    }
  // and the most violated row of each block at the warm start (the shifted previous plan)
  const bool warmFits = warm.z.rows() == n && warm.z.cols() == st.N + 1;
  VectorXd val;
  auto mostViolated = [&](size_t j, const VectorXd& at) -> Index {
    const auto& blk = st.rows[j];
    val.noalias() = blk.A() * at;
    const auto bb = st.b(blk);
    Index best = -1;
    double worst = 0.0;
    for (Index r = 0; r < blk.A().rows(); ++r) {
      const double viol = val(r) - bb(r);
      if (viol > 1e-9 * (1.0 + std::abs(bb(r))) && viol > worst && !in[static_cast<size_t>(start[j] + r)]) {
        worst = viol;
        best = start[j] + r;
      }
    }
    return best;
  };
  if (warmFits)
    for (size_t j = 0; j < st.rows.size(); ++j)
      if (st.rows[j].zi > 0) {
        const Index g = mostViolated(j, warm.z.col(st.rows[j].zi));
        if (g >= 0) add(g);
      }
  Index built = 0;
  int iterations = 0;
  auto buildRows = [&]() {
    const Index k = static_cast<Index>(work.size());
    qp.Ain.conservativeResize(k, nc);
    qp.bin.conservativeResize(k);
    for (; built < k; ++built) {
      const Index g = work[static_cast<size_t>(built)];
      const auto& blk = st.rows[static_cast<size_t>(blockOf[static_cast<size_t>(g)])];
      const Index r = g - start[static_cast<size_t>(blockOf[static_cast<size_t>(g)])];
      if (blk.zi < 0) {
        qp.Ain.row(built).setZero();
        qp.Ain.row(built).segment(n + m * blk.wb, m) = blk.A().row(r);
        qp.bin(built) = st.b(blk)(r);
      } else {
        qp.Ain.row(built).noalias() = blk.A().row(r) * T.middleRows(n * blk.zi, n);
        qp.bin(built) = st.b(blk)(r) - blk.A().row(r).dot(psi.segment(n * blk.zi, n));
      }
    }
  };
  qp.Ain.resize(0, nc);
  qp.bin.resize(0);
  for (int round = 0; round <= kMaxRounds; ++round) {
    if (round == kMaxRounds) {  // the working set did not settle: every row
      for (Index g = 0; g < total; ++g) add(g);
    }
    buildRows();
    if (budget) {  // deadline mode: what is left of the level's budget
      const double left = budget();
      if (left <= 0) {
        solver::QpSolution out;
        out.status = solver::QpStatus::TimeLimit;
        out.iterations = iterations;
        return out;
      }
      qpSolver.setTimeLimit(left);
    }
    solver::QpSolution sol = qpSolver.solve(qp, &ws);
    iterations += sol.iterations;
    sol.iterations = iterations;
    kept = static_cast<Index>(work.size());
    if (sol.status == solver::QpStatus::Infeasible || sol.status == solver::QpStatus::TimeLimit) return sol;
    if (!sol.ok()) {
      if (static_cast<Index>(work.size()) == total) return sol;
      round = kMaxRounds - 1;  // a failure on the working set: every row next
      continue;
    }
    const VectorXd Z = T * sol.x + psi;
    bool added = false;
    for (size_t j = 0; j < st.rows.size(); ++j) {
      const auto& blk = st.rows[j];
      const Index g = blk.zi < 0 ? mostViolated(j, sol.x.segment(n + m * blk.wb, m)) : mostViolated(j, Z.segment(n * blk.zi, n));
      if (g >= 0) {
        add(g);
        added = true;
      }
    }
    if (!added) {
      lastActive.clear();
      for (int a : sol.activeSet) lastActive.push_back(work[static_cast<size_t>(a)]);
      return sol;
    }
    ws.activeSet = sol.activeSet;
  }
  return {};  // not reached
}
}  // namespace

// What a linear level's condensed QP keeps between steps (DESIGN section 8, "setup once"): for one
// role (top, or under a given parent design, with or without a fixed z_0) and one blocking phase
// k mod r, with z_{i+1} = (A + B Kp) z_i + B w_blk(i) + B o_i and yc = [z_0; w]:
// z = T yc + psi, the cost Hessian, and each row block's map A_j T_i (and |A_j T_i| for the bound).
struct Level::Condensed {
  std::uint64_t id = 0;  ///< unique among all set-ups ever made (a workspace's caches key on it)
  long phase = 0;
  std::uint64_t parentId = 0;
  bool fixed = false;
  Eigen::Index rows = 0;
  MatrixXd Kp, Ac, T, H;
  // the gradient is affine in the offsets o (under a parent; o = 0 for a top level): g = Go vec(o) + g0
  MatrixXd Go;
  VectorXd g0;
  std::vector<MatrixXd> AT, absAT;  ///< per row block of Structure::rows (empty for input blocks)
};

const Level::Condensed& Level::condensed(const Structure& st, const LevelRequest& req) {
  const long r = spec_.blocking;
  const long phase = ((req.k % r) + r) % r;
  const std::uint64_t parentId = req.parentSpec ? req.parentSpec->designId : 0;
  for (const auto& c : condensed_)
    if (c->phase == phase && c->parentId == parentId && c->fixed == req.fixInitialState && c->rows == st.numRows() &&
        c->Kp == st.Kp)
      return *c;
  const Index n = st.n, m = st.m;
  auto c = std::make_shared<Condensed>();
  static std::atomic<std::uint64_t> setups{0};
  c->id = ++setups;
  c->phase = phase;
  c->parentId = parentId;
  c->fixed = req.fixInitialState;
  c->rows = st.numRows();
  c->Kp = st.Kp;
  c->Ac = spec_.A + spec_.B * st.Kp;
  const control::Prediction pred = control::condense(c->Ac, spec_.B, st.blk);
  // Every phase's QP has the same size: the most blocks any phase has (N steps starting anywhere in
  // a block touch up to (N + r - 2) / r + 1 of them). A phase with fewer has a last input block
  // that no row and no stage touches, held at 0 by a unit cost, so that the solver's buffers
  // keep their sizes from phase to phase.
  const int nbq = static_cast<int>((st.N + r - 2) / r + 1);
  const Index nc = n + m * nbq;
  c->T.setZero(n * (st.N + 1), nc);  // [Phi Gamma 0]
  c->T.leftCols(n) = pred.Phi;
  c->T.middleCols(n, m * st.nb) = pred.Gamma;
  // paper eq. (cost_fun): the Hessian of sum |z_i - r|_Q^2 + |v_i - v_ss|_R^2 + |z_N - r|_P^2 over yc
  c->H = MatrixXd::Zero(nc, nc);
  MatrixXd Sv(m, nc);
  for (int i = 0; i <= st.N; ++i) {
    const auto Ti = c->T.middleRows(n * i, n);
    const MatrixXd& W = i < st.N ? spec_.Q : spec_.P;
    c->H.noalias() += 2 * Ti.transpose() * W * Ti;
    if (i == st.N) break;
    Sv.noalias() = st.Kp * Ti;  // v_i = Sv yc + sv
    Sv.block(0, n + m * st.blk[static_cast<size_t>(i)], m, m) += MatrixXd::Identity(m, m);
    c->H.noalias() += 2 * Sv.transpose() * spec_.R * Sv;
  }
  c->H = 0.5 * (c->H + c->H.transpose()).eval();
  {
    // paper eq. (cost_fun), its linear term: with psi_i = Psi_i vec(o) (psi_{i+1} = Ac psi_i + B o_i),
    // v_i = Sv_i yc + Kp psi_i + o_i and g = sum_i T_i' 2 W (psi_i - r) + Sv_i' 2 R (o_i + Kp psi_i - v_ss)
    const Index mN = m * st.N;
    MatrixXd Psi = MatrixXd::Zero(n, mN), PsiNext(n, mN), SvR(nc, m), TW(nc, n);
    c->Go.setZero(nc, mN);
    c->g0.setZero(nc);
    for (int i = 0; i <= st.N; ++i) {
      const auto Ti = c->T.middleRows(n * i, n);
      const MatrixXd& W = i < st.N ? spec_.Q : spec_.P;
      TW.noalias() = 2 * Ti.transpose() * W;
      c->Go.noalias() += TW * Psi;
      c->g0.noalias() -= TW * spec_.target;
      if (i == st.N) break;
      Sv.noalias() = st.Kp * Ti;
      Sv.block(0, n + m * st.blk[static_cast<size_t>(i)], m, m) += MatrixXd::Identity(m, m);
      SvR.noalias() = 2 * Sv.transpose() * spec_.R;
      c->Go.noalias() += SvR * (st.Kp * Psi);
      c->Go.middleCols(m * i, m) += SvR;
      c->g0.noalias() -= SvR * spec_.vss;
      PsiNext.noalias() = c->Ac * Psi;
      PsiNext.middleCols(m * i, m) += spec_.B;
      Psi.swap(PsiNext);
    }
  }
  for (int b = st.nb; b < nbq; ++b) c->H.block(n + m * b, n + m * b, m, m).setIdentity();  // the unused block
  c->AT.resize(st.rows.size());
  c->absAT.resize(st.rows.size());
  const bool screened = screensRows(spec_, st.numRows());  // maps its rows itself
  for (size_t j = 0; j < st.rows.size() && !screened; ++j) {
    const auto& blk = st.rows[j];
    if (blk.zi < 0) continue;
    c->AT[j].noalias() = blk.A() * c->T.middleRows(n * blk.zi, n);
    c->absAT[j] = c->AT[j].cwiseAbs();
  }
  if (req.parentSpec && parentId == 0) {  // a parent design not owned by a Level: no identity to key on
    uncached_ = std::move(c);
    return *uncached_;
  }
  condensed_.push_back(std::move(c));
  spdlog::debug("{}: condensed QP set up for blocking phase {} {} ({} set-ups kept: one per phase and role)", spec_.name, phase,
                req.parentSpec ? "under its parent" : "as the top level", condensed_.size());
  return *condensed_.back();
}


namespace {
// Ain x of a set-up's all-rows problem through its stages (solver::RowProduct): the predicted
// states z_{i+1} = Ac z_i + B w_{blk(i)} from z_0 (the rows of T = [Phi Gamma 0], paper eq.
// (pred) condensed), then each run of row blocks with one matrix on consecutive stages (or input
// blocks) as one product A [z_i ... z_{i+c-1}], whose column-major result is the run's rows.
class StageRows final : public solver::RowProduct {
 public:
  StageRows(const MatrixXd& Ac, const MatrixXd& B, const std::vector<int>& blk, const std::vector<Level::Structure::Rows>& rows,
            Index allRows)
      : n_(Ac.rows()), m_(B.cols()), Ac_(Ac), B_(B), blk_(blk), Z_(Ac.rows(), static_cast<Index>(blk.size()) + 1),
        rows_(allRows) {
    // (the matrices are copied: the design may go before this)
    forEachRun(rows, [&](const Level::Structure::Rows& r, int count) {
      runs_.push_back({r.A(), r.zi >= 0, r.zi >= 0 ? r.zi : r.wb, count, r.off});
    });
  }
  void multiply(const Eigen::Ref<const VectorXd>& x, Eigen::Ref<VectorXd> out) override {
    // the states' recursion with the dimensions known to the compiler where they are small
    if (m_ == 1) {
      switch (n_) {
        case 1: predict<1, 1>(x); break;
        case 2: predict<2, 1>(x); break;
        case 3: predict<3, 1>(x); break;
        case 4: predict<4, 1>(x); break;
        default: predict<0, 1>(x); break;
      }
    } else if (m_ == 2) {
      switch (n_) {
        case 2: predict<2, 2>(x); break;
        case 3: predict<3, 2>(x); break;
        case 4: predict<4, 2>(x); break;
        default: predict<0, 2>(x); break;
      }
    } else {
      predict<0, 0>(x);
    }
    for (const auto& r : runs_)  // out = A [c_first ... c_{first+count-1}]
      runProduct<Into::Set>(r.A, r.onState ? Z_.data() + n_ * r.first : x.data() + n_ + m_ * r.first, r.count, out.data() + r.off);
    if (out.size() > rows_) out.tail(out.size() - rows_).setZero();  // the padding rows 0 x <= 1
  }

 private:
  struct Run {
    MatrixXd A;
    bool onState;
    int first, count;
    Index off;
  };
  // z_{i+1} = Ac z_i + B w_{blk(i)} into Z_'s columns (NX, MU: the state and input dimensions, 0
  // when not fixed)
  template <int NX, int MU>
  void predict(const Eigen::Ref<const VectorXd>& x) {
    const Index n = NX > 0 ? NX : n_, m = MU > 0 ? MU : m_;
    const int N = static_cast<int>(blk_.size());
    const double* __restrict a = Ac_.data();
    const double* __restrict b = B_.data();
    double* __restrict Z = Z_.data();
    for (Index r = 0; r < n; ++r) Z[r] = x(r);
    for (int i = 0; i < N; ++i) {
      const double* z = Z + n * i;
      const double* w = x.data() + n + m * blk_[static_cast<size_t>(i)];
      double* zn = Z + n * (i + 1);
      for (Index r = 0; r < n; ++r) {
        double acc = 0.0;
        for (Index c = 0; c < n; ++c) acc += a[r + n * c] * z[c];
        for (Index c = 0; c < m; ++c) acc += b[r + n * c] * w[c];
        zn[r] = acc;
      }
    }
  }
  Index n_, m_;
  MatrixXd Ac_, B_;
  std::vector<int> blk_;
  MatrixXd Z_;  ///< the predicted states, one column per stage
  std::vector<Run> runs_;
  Index rows_;
};
}  // namespace

// The per-solve workspace: every buffer of a step's problem, kept between solves.
struct Level::Work {
  Structure st;
  Plan roll;  ///< a real-time iteration's point rolled out through the model (Level::solve)
  VectorXd psi, hiBuf, offBuf, y, Z, shift, wc, wh, dyn, yc, zc;
  MatrixXd wLo, wHi;
  solver::QpProblem qp;
  solver::QpSolution sol;
  solver::QpWarmStart ws;
  std::unique_ptr<LevelNlp> nlp;  ///< a nonlinear level's problem object (over st), reused
  int nlpN = -1, nlpNb = -1;
  solver::NlpWarmStart nlpWarm, nlpCold;
  solver::NlpResult nlpResult;
  // Warm start of the pruned condensed QP by the rows themselves, not their positions (which move
  // with pruning and with the horizon's shift): each active row of the last solve as its matrix,
  // stage (or input block) and row, found again at the stage it has now.
  struct ActiveRow {
    const MatrixXd* A;
    int zi, wb;
    Index r;
  };
  std::vector<ActiveRow> lastActive;
  // The spread of each row block over the pruning box, |A_j T_i| [eHalf; wh], per set-up, for the
  // input half-widths wh it was last computed for: constant for a top level and for an unblocked
  // level under a parent, so a step recomputes it only when wh changes. (In the workspace, not in
  // the set-up: replicas on other threads share the set-ups.)
  struct Spread {
    std::uint64_t of = 0;  ///< Condensed::id
    VectorXd wh;
    std::vector<VectorXd> rows;
  };
  std::deque<Spread> spreads;  ///< (a deque: the pointers stay valid as it grows)
  // A set-up's problem with every row (DESIGN section 8): H and Ain are built once, a step writes
  // only g and bin. Solved instead of the pruned problem from the first solve on (Level::solve).
  struct AllRows {
    std::uint64_t of = 0;  ///< Condensed::id
    solver::QpProblem qp;
    std::vector<int> blockOf, rowOf;  ///< row of qp.Ain -> its block, its row in the block
    std::unique_ptr<StageRows> product;  ///< qp.rowProduct
  };
  std::deque<AllRows> allRows;
  /// The set-up's all-rows problem, built at its first use, with at least `room` rows (the rows
  /// beyond the set-up's are 0 x <= 1: every problem of a level has as many rows, so that the
  /// solver's result keeps its sizes)
  AllRows& allRowsFor(const Condensed& c, const Structure& st, Index room, const MatrixXd& B);
  static void pad(AllRows& e, Index room);
  long lastK = 0;
  int lastN = -1, lastNb = -1;  ///< the horizon and input blocks of the last solve (its last stage and block)
  Index lastKept = 0;            ///< rows of qp.Ain the last solve used (beyond: 0 x <= 1)
  std::vector<int> keptOf;      ///< global row -> its row in qp.Ain, or -1
  std::vector<int> blockOfKept;  ///< row of qp.Ain -> its block
  std::vector<int> rowOfKept;    ///< row of qp.Ain -> its row in the block
};
namespace {
std::uint64_t newMatricesId() {  // QpProblem::matricesId: one per matrices ever built
  static std::atomic<std::uint64_t> ids{0};
  return ++ids;
}
}  // namespace

void Level::Work::pad(AllRows& e, Index room) {
  const Index had = e.qp.Ain.rows();
  if (had >= room) return;
  e.qp.matricesId = newMatricesId();  // other matrices: another id
  e.qp.Ain.conservativeResize(room, Eigen::NoChange);  // (the row product writes the padding rows as 0)
  e.qp.Ain.bottomRows(room - had).setZero();
  e.qp.bin.conservativeResize(room);
  e.qp.bin.tail(room - had).setOnes();
  e.blockOf.resize(static_cast<size_t>(room), 0);
  e.rowOf.resize(static_cast<size_t>(room), 0);
}

// The set-up's all-rows problem in the workspace, built at its first use (Level::prepare does it
// for every phase, so that the loop does not allocate).
Level::Work::AllRows& Level::Work::allRowsFor(const Condensed& c, const Structure& st, Index room, const MatrixXd& B) {
  for (auto& e : allRows)
    if (e.of == c.id) {
      pad(e, room);
      return e;
    }
  if (allRows.size() >= 16) allRows.clear();  // (set-ups not kept by the level: bounded)
  allRows.emplace_back();
  AllRows& e = allRows.back();
  e.of = c.id;
  const Index n = st.n, m = st.m, nc = c.T.cols(), rows = std::max(st.numRows(), room);
  e.qp.matricesId = newMatricesId();  // its H and Ain never change
  e.qp.H = c.H;
  e.qp.g.setZero(nc);
  e.qp.Aeq.resize(0, nc);
  e.qp.beq.resize(0);
  e.qp.Ain.setZero(rows, nc);
  e.qp.bin.setOnes(rows);  // (the padding rows' 0 x <= 1; the others are written per step)
  e.blockOf.assign(static_cast<size_t>(rows), 0);
  e.rowOf.assign(static_cast<size_t>(rows), 0);
  for (size_t j = 0; j < st.rows.size(); ++j) {
    const auto& blk = st.rows[j];
    const Index k = blk.A().rows();
    if (blk.zi < 0)
      e.qp.Ain.block(blk.off, n + m * blk.wb, k, m) = blk.A();
    else
      e.qp.Ain.middleRows(blk.off, k) = c.AT[j];
    for (Index r = 0; r < k; ++r) {
      e.blockOf[static_cast<size_t>(blk.off + r)] = static_cast<int>(j);
      e.rowOf[static_cast<size_t>(blk.off + r)] = static_cast<int>(r);
    }
  }
  e.product = std::make_unique<StageRows>(c.Ac, B, st.blk, st.rows, st.numRows());
  e.qp.rowProduct = e.product.get();
  return e;
}
Level::WorkHolder::WorkHolder() : work(std::make_unique<Work>()) {}
Level::WorkHolder::~WorkHolder() = default;
Level::WorkHolder::WorkHolder(const WorkHolder&) : work(std::make_unique<Work>()) {}
Level::WorkHolder& Level::WorkHolder::operator=(const WorkHolder&) {
  work = std::make_unique<Work>();
  return *this;
}
Level::WorkHolder::WorkHolder(WorkHolder&&) noexcept = default;
Level::WorkHolder& Level::WorkHolder::operator=(WorkHolder&&) noexcept = default;

bool Level::allRowsApply(const Structure& st, const LevelRequest& req) const {
  // a solver that keeps what it derives from a problem's matrices (QpProblem::matricesId), not
  // under constraint generation, and no fixed z_0 (its equality rows are added per step)
  return spec_.qp && spec_.qp->keepsMatrices() && !screensRows(spec_, st.numRows()) &&
         !req.fixInitialState && st.fixedZ0.size() == 0;
}

void Level::prepare(const LevelSpec* parentSpec, bool fixInitialState) {
  if (!spec_.linear || !spec_.qp || spec_.qp->staged()) return;
  if (!parentSpec && !spec_.terminal) return;  // never a top level
  const int N = spec_.horizon, r = spec_.blocking;
  const Index n = spec_.model->nx(), m = spec_.model->nu();
  Plan parent;  // any plan long enough: the set-up does not depend on its values
  parent.z = MatrixXd::Zero(n, N + r + 1);
  parent.v = MatrixXd::Zero(m, N + r);
  for (int phase = 0; phase < r; ++phase) {
    LevelRequest req;
    req.k = phase;
    req.anchor = VectorXd::Zero(n);
    req.parent = parentSpec ? &parent : nullptr;
    req.parentSpec = parentSpec;
    req.fixInitialState = fixInitialState;
    const Structure st = build(req, false);
    if (spec_.qpLarge && !fixInitialState && useLargeSolver(n + m * st.nb, st.numRows(), spec_.rowScreening)) continue;
    const Condensed& c = condensed(st, req);
    maxRows_ = std::max(maxRows_, st.numRows());
    // (a fixed z_0, the asynchronous Parent's, is solved pruned: Level::solve)
    if (allRowsApply(st, req)) work_.work->allRowsFor(c, st, maxRows_, spec_.B);
    else spec_.qp->prepare(c.H);
  }
  // each phase's problem with every row, padded to the level's most rows (every role's so far), and
  // the solver given it: it factorises the Hessian and derives what it keeps from the rows now,
  // not at the first solve
  for (auto& e : work_.work->allRows) {
    Work::pad(e, maxRows_);
    spec_.qp->prepare(e.qp);
  }
}

void Level::reset() {
  if (spec_.qp) spec_.qp->reset();  // (its answers from now on those of a solver just made)
  if (spec_.qpLarge) spec_.qpLarge->reset();
  lastActiveRows_.clear();
  lastNlp_ = {};
  lastNlpOk_ = false;
  work_.work->lastActive.clear();
  work_.work->lastK = 0;
  work_.work->lastN = work_.work->lastNb = -1;
}

LevelResult Level::solve(const LevelRequest& req) {
  LevelResult res;
  solve(req, res);
  return res;
}

void Level::solve(const LevelRequest& req, LevelResult& res) {
  const auto t0 = std::chrono::steady_clock::now();
  res.solved = res.infeasible = res.deadlineFallback = res.deadlineIterate = res.oneIterationRefused = false;
  res.inflation = std::max(0.0, req.tubeInflation);
  res.status = LevelStatus::NumericalFailure;
  res.fault.clear();
  res.solveMs = 0.0;
  res.iterations = 0;
  res.qpRows = 0;
  res.residual = 0.0;
  res.kktResidual = std::numeric_limits<double>::quiet_NaN();
  Work& wk = *work_.work;
  Structure& st = wk.st;
  build(req, !spec_.linear, st);
  warmStart(req, res.warmStart);
  res.warmStartViolation = rowsViolation(st, res.warmStart);  // Theorem 2: <= 0 under a parent
  const Index n = st.n, m = st.m;
  VectorXd& y = wk.y;
  bool haveY = false;  // y holds the solver's point (a solution, or a cut solve's last iterate)
  // a fixed initial state is an equality of the condensed QP: the dense solver (checked by StackController)
  solver::QpSolver* const qpSolver =
      spec_.linear && spec_.qpLarge && !req.fixInitialState && useLargeSolver(n + m * st.nb, st.numRows(), spec_.rowScreening)
          ? spec_.qpLarge.get() : spec_.qp.get();
  if (req.fixInitialState && qpSolver && qpSolver->staged())
    throw Error(spec_.name + ": a fixed initial state (asynchronous Parent) needs a condensed QP solver, not " + qpSolver->name());
  solver::StagedQpSolver* const staged = spec_.linear ? qpSolver->staged() : nullptr;
  // Deadline mode (DESIGN section 8): the candidate is the warm start computed above -- Theorem 2's
  // under a parent, feasible by construction; for a top level the shifted previous plan with the
  // terminal-gain tail, so a top level is timed only once it has a plan. The solver gets what is
  // left of the budget; a solve that runs out of it applies the candidate (deadlineFallback).
  // A candidate that violates a row (after a tube exit, or a new top whose previous plan was made
  // under a parent) is no fallback: such a solve runs untimed.
  const bool timed = spec_.deadlineMs > 0 && (req.parent || (req.previous && req.previous->valid())) &&
                     res.warmStartViolation <= 1e-9 * (1.0 + res.warmStart.z.lpNorm<Eigen::Infinity>());
  const auto deadline = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double, std::milli>(spec_.deadlineMs));
  const std::function<double()> budget = timed ? std::function<double()>([deadline] {
    return std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
  }) : std::function<double()>();
  auto outOfTime = [&]() {  // before the solve: no budget left for it
    if (!timed) {
      if (spec_.linear) qpSolver->setTimeLimit(0.0);
      else spec_.nlp->setTimeLimit(0.0);
      return false;
    }
    const double left = budget();
    if (left <= 0) return true;
    if (spec_.linear) qpSolver->setTimeLimit(left);
    else spec_.nlp->setTimeLimit(left);
    return false;
  };
  if (outOfTime()) {
    res.status = LevelStatus::DeadlineBeforeSolve;
    res.deadlineFallback = true;
  } else if (staged) {
    // uncondensed: one stage per predicted step, the corridor facets as stage rows
    solver::OcpWarmStart ws;
    const solver::OcpQp ocp = stageQp(st, spec_, res.warmStart, ws);
    const auto tq = std::chrono::steady_clock::now();
    solver::OcpQpSolution sol = staged->solve(ocp, &ws);
    if (qpSolver == spec_.qpLarge.get() && sol.status != solver::QpStatus::Optimal && sol.status != solver::QpStatus::Infeasible &&
        sol.status != solver::QpStatus::TimeLimit && !spec_.qp->staged()) {
      // "auto": an interior-point run that did not converge (iteration cap, round-off of the
      // barrier) is solved again, condensed, by the dense solver
      const solver::QpProblem dense = solver::toDense(ocp);
      spec_.qp->setTimeLimit(timed ? std::max(budget(), 1e-9) : 0.0);  // deadline mode: what is left
      const solver::QpSolution d = spec_.qp->solve(dense);
      spdlog::debug("{}: k={} stage QP {}; the dense solver: {}", spec_.name, req.k, solver::toString(sol.status), solver::toString(d.status));
      if (!d.ok() && d.status == solver::QpStatus::TimeLimit) sol.status = solver::QpStatus::TimeLimit;
      if (d.ok()) {
        sol.status = solver::QpStatus::Optimal;
        Index off = 0;
        for (size_t i = 0; i < ocp.stages.size(); ++i) {
          sol.x[i] = d.x.segment(off, ocp.stages[i].nx());
          sol.u[i] = d.x.segment(off + ocp.stages[i].nx(), ocp.stages[i].nu());
          off += ocp.stages[i].nx() + ocp.stages[i].nu();
        }
      }
    }
    if (spdlog::should_log(spdlog::level::debug))  // (the solver's name is a string made per call: not when quiet)
      spdlog::debug("{}: k={} stage QP, {} stages ({}), {} iterations, {:.3f} ms (build {:.3f} ms): {}", spec_.name, req.k,
                  st.N + 1, qpSolver->name(), sol.iterations, msSince(tq), std::chrono::duration<double, std::milli>(tq - t0).count(),
                  solver::toString(sol.status));
    res.status = levelStatus(sol.status);
    res.iterations = sol.iterations;
    res.infeasible = sol.status == solver::QpStatus::Infeasible;
    res.deadlineFallback = timed && sol.status == solver::QpStatus::TimeLimit;
    const bool iterate = res.deadlineFallback && sol.x.size() == ocp.stages.size() && sol.u.size() == ocp.stages.size();
    if (sol.ok() || iterate) {  // a cut solve's last iterate is looked at below
      res.solved = sol.ok();
      if (y.size() < st.ny) y.resize(st.ny);  // grows only: its head holds the point
      haveY = true;
      for (int i = 0; i <= st.N; ++i) y.segment(st.zCol(i), n) = sol.x[static_cast<size_t>(i)].head(n);
      for (int i = 0; i < st.N; ++i)
        if (sol.u[static_cast<size_t>(i)].size()) y.segment(st.wCol(st.blk[static_cast<size_t>(i)]), m) = sol.u[static_cast<size_t>(i)];
    }
  } else if (spec_.linear) {
    // Condense: z_i = Phi_i z_0 + Gamma_i w + psi_i with z_{i+1} = (A + B Kp) z_i + B w_blk(i) + B o_i,
    // decision vector yc = [z_0; w]; rows and cost are mapped stage by stage.
    // Set up once (DESIGN section 8): T = [Phi Gamma], the Hessian and each row block's map depend
    // only on the role and the blocking phase; per step only psi, the gradient and the rhs change.
    const Condensed& c = condensed(st, req);
    const MatrixXd& T = c.T;
    const Index nc = T.cols();
    // the offsets' trajectory psi (psi_{i+1} = Ac psi_i + B o_i, psi_0 = 0): zero for a top level
    VectorXd& psi = wk.psi;
    psi.setZero(n * (st.N + 1));
    const bool offsets = req.parent != nullptr;  // st.o = 0 otherwise
    if (offsets)
      for (int i = 0; i < st.N; ++i) {
        addProduct(c.Ac, psi.data() + n * i, psi.data() + n * (i + 1));
        addProduct(spec_.B, st.o.data() + m * i, psi.data() + n * (i + 1));
      }
    const bool screen = screensRows(spec_, st.numRows());
    // Every row (the set-up's problem, whose matrices never change: a step writes only g and bin,
    // and the solver takes A_j z_i through the stages, StageRows) when the solver keeps what it
    // derives from the matrices; otherwise only the rows that can be active (below), copied afresh.
    // Through the stages, a pass over all of case study 1's Parent rows costs fewer instructions
    // than a dense pass over the 272 that can be active at its first solve.
    const bool useAll = allRowsApply(st, req) && &c != uncached_.get();
    Work::AllRows* all = useAll ? &wk.allRowsFor(c, st, maxRows_, spec_.B) : nullptr;
    solver::QpProblem& qp = useAll ? all->qp : wk.qp;
    // cost, paper eq. (cost_fun): sum |z_i - r|_Q^2 + |v_i - v_ss|_R^2 + |z_N - r|_P^2, its gradient
    // affine in the offsets (set up once): g = Go vec(o) + g0
    if (!useAll) qp.H = c.H;  // (the all-rows problem has it from its set-up)
    qp.g = c.g0;
    if (offsets) qp.g.noalias() += c.Go * Eigen::Map<const VectorXd>(st.o.data(), m * st.N);
    if (st.fixedZ0.size()) {  // DESIGN section 8: z_0 = z^{P,old}_{k+d}
      qp.Aeq.setZero(n, nc);
      qp.Aeq.leftCols(n).setIdentity();
      qp.beq = st.fixedZ0;
    } else if (!useAll) {
      qp.Aeq.resize(0, nc);
      qp.beq.resize(0);
    }
    solver::QpSolution& sol = wk.sol;
    Index kept = 0;
    const auto tq = std::chrono::steady_clock::now();
    if (screen) {
      sol = solveScreened(st, T, psi, res.warmStart, *spec_.qp, qp, lastActiveRows_, kept, budget);
      wk.lastKept = qp.Ain.rows();  // every row of its working set is in use
    } else if (useAll) {
      // every row at its place in bAll's numbering: only the right-hand sides are written
      qp.bin.head(st.numRows()) = st.bAll.head(st.numRows());
      if (offsets) blocksProduct<Into::Sub>(st, psi.data(), nullptr, qp.bin.data());  // b - A_j psi_i (state rows)
      kept = st.numRows();
    } else {
      // Rows that cannot be active are dropped (DESIGN section 6): an interval bound of A z_i over
      // z_0 in anchor (-) E (E's bounding box) and each block's input range.
      const VectorXd& eHalf = spec_.tubeHalfWidths;
      const LevelSpec& vs = req.parent ? *req.parentSpec : spec_;
      if (wk.wLo.rows() != m || wk.wLo.cols() < st.nb) {  // grow only: phases differ in their number of blocks
        wk.wLo.resize(m, st.nb);
        wk.wHi.resize(m, st.nb);
        wk.wc.resize(m * st.nb);
        wk.wh.resize(m * st.nb);
      }
      auto wLo = wk.wLo.leftCols(st.nb);
      auto wHi = wk.wHi.leftCols(st.nb);
      wLo.setConstant(kInf);
      wHi.setConstant(-kInf);
      VectorXd& shift = wk.shift;
      for (int i = 0; i < st.N; ++i) {
        const int b = st.blk[static_cast<size_t>(i)];
        if (req.parent)
          shift = req.parent->input(req.k + i);
        else
          shift.setZero(m);
        wLo.col(b) = wLo.col(b).cwiseMin(vs.vLower - shift);
        wHi.col(b) = wHi.col(b).cwiseMax(vs.vUpper - shift);
      }
      auto wc = wk.wc.head(m * st.nb);
      auto wh = wk.wh.head(m * st.nb);
      for (int b = 0; b < st.nb; ++b) {
        wc.segment(m * b, m) = 0.5 * (wLo.col(b) + wHi.col(b));
        wh.segment(m * b, m) = 0.5 * (wHi.col(b) - wLo.col(b));
      }
      const bool boundable = wc.allFinite() && wh.allFinite() && eHalf.allFinite();
      const Work::Spread* spread = nullptr;
      if (boundable) {
        // The interval bound of A_j z_i over z_0 in anchor (-) box(eHalf) and the blocks' input
        // boxes wc +- wh is A_j zc_i + |A_j T_i| [eHalf; wh], with the centre trajectory
        // zc = T [anchor; wc] + psi: one product with T, then n columns per row (not n + m nb).
        if (wk.yc.size() < n + m * st.nb) wk.yc.resize(n + m * st.nb);  // grows only: phases differ in their blocks
        auto yc = wk.yc.head(n + m * st.nb);
        yc.head(n) = req.anchor;
        yc.tail(m * st.nb) = wc;
        wk.zc.noalias() = T.leftCols(n + m * st.nb) * yc;
        wk.zc += psi;
        Work::Spread* sp = nullptr;
        for (auto& e : wk.spreads)
          if (e.of == c.id) sp = &e;
        if (!sp) {  // a set-up seen for the first time (once per blocking phase)
          if (wk.spreads.size() >= 16) wk.spreads.clear();  // (set-ups not kept by the level: bounded)
          wk.spreads.emplace_back();
          sp = &wk.spreads.back();
          sp->of = c.id;
        }
        if (sp->wh.size() != wh.size() || sp->wh != wh || sp->rows.size() != st.rows.size()) {
          sp->rows.resize(st.rows.size());
          for (size_t j = 0; j < st.rows.size(); ++j) {
            if (st.rows[j].zi <= 0) continue;
            sp->rows[j].noalias() = c.absAT[j].leftCols(n) * eHalf;
            sp->rows[j].noalias() += c.absAT[j].middleCols(n, m * st.nb) * wh;
          }
          sp->wh = wh;
        }
        spread = sp;
      }
      // qp.Ain keeps the most rows ever kept (it only grows): the kept rows first, then rows
      // 0 x <= 1 that no solver can find violated or active, so that a step does not reallocate it
      if (qp.Ain.cols() != nc) {
        qp.Ain.resize(0, nc);
        qp.bin.resize(0);
        wk.lastKept = 0;
      }
      auto ensure = [&](Index rows) {  // room for every row of the phase, at its first solve
        if (qp.Ain.rows() >= rows) return;
        const Index room = std::max({rows, st.numRows(), maxRows_});  // maxRows_: every phase (prepare)
        const Index had = qp.Ain.rows();
        qp.Ain.conservativeResize(room, nc);
        qp.bin.conservativeResize(room);
        qp.Ain.bottomRows(room - had).setZero();  // padding rows are 0 from here on
        qp.bin.tail(room - had).setOnes();
      };
      Index maxRows = 0;  // hi and off: heads of buffers sized for the largest block
      for (const auto& blk : st.rows) maxRows = std::max(maxRows, blk.A().rows());
      if (wk.hiBuf.size() < maxRows) {
        wk.hiBuf.resize(maxRows);
        wk.offBuf.resize(maxRows);
      }
      wk.keptOf.assign(static_cast<size_t>(st.numRows()), -1);
      if (wk.blockOfKept.size() < static_cast<size_t>(std::max(st.numRows(), maxRows_))) {
        wk.blockOfKept.resize(static_cast<size_t>(std::max(st.numRows(), maxRows_)));
        wk.rowOfKept.resize(wk.blockOfKept.size());
      }
      auto keep = [&](size_t j, Index r) {  // row r of block j is row `kept` of qp.Ain
        wk.keptOf[static_cast<size_t>(st.rows[j].off + r)] = static_cast<int>(kept);
        wk.blockOfKept[static_cast<size_t>(kept)] = static_cast<int>(j);
        wk.rowOfKept[static_cast<size_t>(kept)] = r;
        ++kept;
      };
      for (size_t j = 0; j < st.rows.size(); ++j) {
        const auto& blk = st.rows[j];
        const Index k = blk.A().rows();
        const auto bb = st.b(blk);
        auto hi = wk.hiBuf.head(k);
        auto off = wk.offBuf.head(k);
        ensure(kept + k);
        if (blk.zi < 0) {
          qp.Ain.middleRows(kept, k).setZero();
          qp.Ain.block(kept, n + m * blk.wb, k, m) = blk.A();
          qp.bin.segment(kept, k) = bb;
          for (Index r = 0; r < k; ++r) keep(j, r);
          continue;
        }
        const MatrixXd& AT = c.AT[j];  // A_j T_i, set up once
        off.setZero();
        if (offsets) addProduct(blk.A(), psi.data() + n * blk.zi, off.data());
        if (boundable && blk.zi > 0) {
          hi = spread->rows[j];
          addProduct(blk.A(), wk.zc.data() + n * blk.zi, hi.data());
          for (Index r = 0; r < k; ++r)
            if (hi(r) >= bb(r) - 1e-9 * (1.0 + std::abs(bb(r)))) {
              qp.Ain.row(kept) = AT.row(r);
              qp.bin(kept) = bb(r) - off(r);
              keep(j, r);
            }
        } else {
          qp.Ain.middleRows(kept, k) = AT;
          qp.bin.segment(kept, k) = bb - off;
          for (Index r = 0; r < k; ++r) keep(j, r);
        }
      }
      // padding: the rows the last solve kept beyond this one's (the others are 0 already)
      const Index dirty = std::min(std::max(kept, wk.lastKept), qp.Ain.rows());
      qp.Ain.middleRows(kept, dirty - kept).setZero();
      qp.bin.segment(kept, dirty - kept).setOnes();
      wk.lastKept = kept;
    }
    if (!screen) {
      // warm start: the last solve's active rows at the stages they have now (k moved on by dk
      // steps, the input blocks by db); the initial-state rows stay at stage 0
      if (wk.ws.activeSet.capacity() < static_cast<size_t>(nc)) {  // an active set has at most nc rows
        wk.ws.activeSet.reserve(static_cast<size_t>(nc));
        wk.lastActive.reserve(static_cast<size_t>(nc));
      }
      wk.ws.activeSet.clear();
      const long dk = req.k - wk.lastK, db = req.k / spec_.blocking - wk.lastK / spec_.blocking;
      auto hint = [&](const MatrixXd* A, long zi, long wb, Index r) {  // row r of that block, if kept
        if (wk.ws.activeSet.size() >= static_cast<size_t>(nc)) return;  // (at most nc: no allocation)
        for (const auto& blk : st.rows)
          if (blk.Ap == A && blk.zi == zi && blk.wb == wb) {
            const int at = useAll ? static_cast<int>(blk.off + r) : wk.keptOf[static_cast<size_t>(blk.off + r)];
            if (at >= 0) wk.ws.activeSet.push_back(at);
            return;
          }
      };
      for (const auto& a : wk.lastActive) {
        const bool initial = a.A == &negTubeH_;
        const long zi = a.zi < 0 ? -1 : (initial ? 0 : a.zi - dk), wb = a.wb < 0 ? -1 : a.wb - db;
        if ((a.zi >= 0 && zi >= 0) || (a.wb >= 0 && wb >= 0)) hint(a.A, zi, wb, a.r);  // else shifted out of the horizon
      }
      // then the stages (input blocks) new at the horizon's end: what was active at the last one,
      // tried again (after the rows known to be active, which come first within the nc rows)
      for (const auto& a : wk.lastActive) {
        const bool initial = a.A == &negTubeH_;
        const long zi = a.zi < 0 ? -1 : a.zi - dk, wb = a.wb < 0 ? -1 : a.wb - db;
        if (!initial && a.zi >= 0 && a.zi == wk.lastN && zi >= 0)  // (not when the whole horizon is new)
          for (long s = zi + 1; s <= st.N; ++s) hint(a.A, s, wb, a.r);
        if (a.wb >= 0 && a.wb == wk.lastNb - 1 && wb >= 0)
          for (long b = wb + 1; b < st.nb; ++b) hint(a.A, zi, b, a.r);
      }
      spec_.qp->solveInto(qp, &wk.ws, sol);
      if (sol.ok()) {
        wk.lastActive.clear();
        const std::vector<int>& blockOf = useAll ? all->blockOf : wk.blockOfKept;
        const std::vector<int>& rowOf = useAll ? all->rowOf : wk.rowOfKept;
        for (int a : sol.activeSet) {
          if (a < 0 || a >= kept) continue;
          const auto& blk = st.rows[static_cast<size_t>(blockOf[static_cast<size_t>(a)])];
          wk.lastActive.push_back({blk.Ap, blk.zi, blk.wb, rowOf[static_cast<size_t>(a)]});
        }
        wk.lastK = req.k;
        wk.lastN = st.N;
        wk.lastNb = st.nb;
      }
    }
    if (spdlog::should_log(spdlog::level::debug))  // (the solver's name is a string made per call: not when quiet)
      spdlog::debug("{}: k={} QP {} variables ({}), {} of {} rows {}, {} iterations, {:.3f} ms (build {:.3f} ms): {}", spec_.name,
                  req.k, nc, spec_.qp->name(), kept, st.numRows(), screen ? "in the working set" : useAll ? "(every row)" : "kept", sol.iterations, msSince(tq),
                  std::chrono::duration<double, std::milli>(tq - t0).count(), solver::toString(sol.status));
    res.status = levelStatus(sol.status);
    res.iterations = sol.iterations;
    res.qpRows = kept;
    res.infeasible = sol.status == solver::QpStatus::Infeasible;
    res.deadlineFallback = timed && sol.status == solver::QpStatus::TimeLimit;
    if (sol.ok() || (res.deadlineFallback && sol.x.size() == nc)) {  // a cut solve's last iterate: below
      res.solved = sol.ok();
      if (y.size() < st.ny) y.resize(st.ny);  // grows only: its head holds the point
      haveY = true;
      y.head(n * (st.N + 1)).noalias() = T * sol.x;
      y.head(n * (st.N + 1)) += psi;
      y.segment(st.wCol(0), m * st.nb) = sol.x.segment(n, m * st.nb);
    }
  } else {
    // the NLP's evaluation caches and the solver's warm start and result: kept in the workspace
    if (!wk.nlp || wk.nlpN != st.N || wk.nlpNb != st.nb)
      wk.nlp = std::make_unique<LevelNlp>(st, *spec_.model, nlp_.get(*spec_.model), nlpFd_.get(*spec_.model));
    wk.nlpN = st.N;
    wk.nlpNb = st.nb;
    LevelNlp& nlp = *wk.nlp;
    nlp.forget();  // a new problem: its stage evaluations are not reused
    // with the last solve's duals, or a cold start (its own object, whose duals stay empty)
    const bool duals = lastNlpOk_ && lastNlp_.lambda.size() == nlp.numConstraints();
    solver::NlpWarmStart& ws = duals ? wk.nlpWarm : wk.nlpCold;
    ws.x.resize(st.ny);
    for (int i = 0; i <= st.N; ++i) ws.x.segment(st.zCol(i), n) = res.warmStart.z.col(i);
    blockInputs(st, res.warmStart, st.w);
    ws.x.tail(m * st.nb) = st.w.head(m * st.nb);
    if (duals) {
      ws.lambda = lastNlp_.lambda;
      ws.zl = lastNlp_.zl;
      ws.zu = lastNlp_.zu;
    }
    solver::NlpResult& r = wk.nlpResult;
    std::string fault;
    try {
      spec_.nlp->solveInto(nlp, ws, r);
    } catch (const model::ModelFault& e) {  // the warm start did not need this evaluation: fall back to it
      fault = e.what();
      r.status = solver::NlpStatus::Failed;
      spdlog::warn("{}: k={} model fault during the solve ({}); applying the warm start", spec_.name, req.k, fault);
    }
    if (fault.empty()) {
      res.status = levelStatus(r.status);
    } else {
      res.status = LevelStatus::ModelFault;
      res.fault = fault;
    }
    res.iterations = r.iterations;
    res.residual = std::isnan(r.primalResidual) ? 0.0 : r.primalResidual;
    res.kktResidual = r.dualResidual;
    res.infeasible = r.status == solver::NlpStatus::Infeasible;
    res.deadlineFallback = timed && r.status == solver::NlpStatus::TimeLimit;
    if (r.ok()) {
      res.solved = true;
      y = r.x;
      haveY = true;
      lastNlp_.lambda = r.lambda;
      lastNlp_.zl = r.zl;
      lastNlp_.zu = r.zu;
      lastNlpOk_ = true;
    } else {
      lastNlpOk_ = false;  // (the buffers are kept)
      if (res.deadlineFallback && r.x.size() == st.ny) {  // a cut solve's last iterate: below
        y = r.x;
        haveY = true;
      }
    }
  }
  // The solver's point y as a trajectory of the level's model: its inputs (v_i = Kp z_i + w_blk(i)
  // + o_i) rolled out from its z_0, so the plan is the model's whatever the point's residual; false
  // when the roll-out is not finite or the model faults.
  auto rollOut = [&](Plan& it) {
    it.k0 = req.k;
    it.z.resize(n, st.N + 1);
    it.v.resize(m, st.N);
    it.z.col(0) = y.segment(st.zCol(0), n);
    model::ModelData& data = warm_.get(*spec_.model);
    bool finite = it.z.col(0).allFinite();
    for (int i = 0; i < st.N && finite; ++i) {
      it.v.col(i) = y.segment(st.wCol(st.blk[static_cast<size_t>(i)]), m) + st.o.col(i);
      it.v.col(i).noalias() += st.Kp * it.z.col(i);
      try {
        spec_.model->calc(data, it.z.col(i), it.v.col(i));
      } catch (const model::ModelFault&) {
        return false;
      }
      it.z.col(i + 1) = data.xnext;
      finite = it.z.col(i + 1).allFinite();
    }
    return finite;
  };
  if (res.solved && res.status == LevelStatus::OneIteration) {
    // A real-time iteration's point is not an optimum and meets the dynamics only to its residual:
    // like a cut solve's iterate, it is applied rolled out through the model and only when that
    // roll-out satisfies every row (to kWarmStartTolerance, the rule for any applied plan: the
    // roll-out adds the linearisation's second-order error on active rows); otherwise the
    // candidate (the warm start) is
    Plan& it = wk.roll;
    if (rollOut(it) && rowsViolation(st, it) <= kWarmStartTolerance * (1.0 + it.z.lpNorm<Eigen::Infinity>())) {
      std::swap(res.plan, it);
      res.residual = 0.0;  // a trajectory of the model
      res.solveMs = msSince(t0);
      return;
    }
    res.solved = false;
    res.oneIterationRefused = true;
  }
  if (res.solved) {
    res.plan.k0 = req.k;
    res.plan.z.resize(n, st.N + 1);
    res.plan.v.resize(m, st.N);
    res.plan.z = Eigen::Map<const MatrixXd>(y.data(), n, st.N + 1);  // (y's head: z_0 .. z_N)
    for (int i = 0; i < st.N; ++i) {
      res.plan.v.col(i) = y.segment(st.wCol(st.blk[static_cast<size_t>(i)]), m) + st.o.col(i);
      addProduct(st.Kp, res.plan.z.col(i).data(), res.plan.v.col(i).data());
    }
    if (spec_.linear) {
      double dyn = 0.0;  // the condensed solution satisfies the dynamics up to round-off
      VectorXd& d = wk.dyn;
      for (int i = 0; i < st.N; ++i) {
        d = res.plan.z.col(i + 1);
        subProduct(spec_.A, res.plan.z.col(i).data(), d.data());
        subProduct(spec_.B, res.plan.v.col(i).data(), d.data());
        dyn = std::max(dyn, d.lpNorm<Eigen::Infinity>());
      }
      res.residual = dyn;
    }
  } else {
    res.plan = res.warmStart;  // the documented fallback (feasible by Theorem 2 under a parent)
    res.residual = 0.0;        // simulated with the level's own model
    if (res.deadlineFallback && haveY && y.size() >= st.ny) {
      // Deadline mode: the solver's last iterate replaces the candidate when it is feasible and
      // cheaper. Its inputs (v_i = Kp z_i + w_blk(i) + o_i) are rolled out through the level's model
      // from its z_0, so the plan is a trajectory of the model whatever the iterate's residual.
      Plan it;
      const bool finite = rollOut(it);
      const double tol = 1e-9 * (1.0 + (finite ? it.z.lpNorm<Eigen::Infinity>() : 0.0));
      if (finite && rowsViolation(st, it) <= tol && planCost(it) < planCost(res.warmStart)) {
        res.plan = it;
        res.deadlineIterate = true;
      }
    }
  }
  res.solveMs = msSince(t0);
}

}  // namespace pcmpc::hierarchy
