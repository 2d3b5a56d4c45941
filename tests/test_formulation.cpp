// Unit: framework/hierarchy/level -- the level's formulation, checked against the paper.
//
// Independence. PaperProblem below writes paper eqs. (Parent) and (Child) (with DESIGN.md section 3's
// conventions: target r, steady input v_ss, u = v + K (x - z), blocks anchored to absolute time)
// directly from the text, uncondensed, with nothing taken from level.cpp but the names of the sets
// in LevelSpec (X, V, E = tube.polytope, terminal, P, Q, R, K, target, vss, blocking, horizon, A, B).
// Decision variables are z_0..z_N, v_0..v_{N-1} and one input per block d_b (the top level's input,
// or the Child's increment Delta v); every equation of the paper is a row:
//   (initi)/(initi2)   anchor in {z_0} (+) E            -H_E z_0 <= h_E - H_E anchor
//   (model)/(model2)   z_{i+1} = A z_i + B v_i (or f(z_i, v_i))                i = 0..N-1
//   (state)            z_{i+1} in X                                             i = 0..N-1
//   top:  v_i = d_b(i), (input) v_i in V, (ter) z_N in Z^f
//   child: (input_increment) v_i = v^P_i + K_P (z_i - z^P_i) + d_b(i),
//          (child_nominal_input) v^P_i + d_b(i) in V_P,                         i = 0..N-1
//          (state2) z_j in {z^P_j} (+) E_P                                      j = 0..N
//   cost (cost_fun)/(cost_fun2): sum_i |z_i - r|_Q^2 + |v_i - v_ss|_R^2 + |z_N - r|_P^2
// The block of step i at time k is floor((k + i) / r) - floor(k / r) (computed here, not taken
// from control::blockPattern). Two readings had to be chosen: the Child keeps the terminal weight
// P in its cost, as eq. (cost_fun2) prints it (DESIGN.md section 3 names the terminal cost among the
// top level's items), and every level keeps (state) z_{i+1} in X_l (DESIGN.md section 3; eq. Child
// itself lists only the corridor). Inequality rows are scaled to unit normals, so their violations
// are distances. No row is dropped. The problem is solved by Ipopt (exact Hessian: constant for the
// QPs, central differences of the model's Jacobians for the nonlinear Child) and compared with
// hierarchy::Level::solve on the same request.
//
// Tolerances (the problems are badly scaled, DESIGN.md section 6: cs1 states ~1e4, costs ~1e8).
// Measured worst values in brackets (three-level intermediate level, 121 steps x 94 corridor rows):
//  - cost: |J_pcmpc - J_ipopt| <= 1e-6 |J_ipopt|   [5e-10];
//  - plan: |dz|_inf, |dv|_inf <= 1e-6 (1 + |z|_inf) [5.5e-9]. The cost is 2-strongly convex in
//    (z, v) (Q, R >= I) on a convex feasible set, so the optimum is unique and a feasible plan whose
//    cost is dJ above it lies within sqrt(dJ) of it; the interior point's and the active set's
//    stopping accuracy on active rows grows with the plan's magnitude, hence the relative scale;
//  - every row of the independent formulation on pcmpc's plan: distance <= 1e-6 (1 + |plan|_inf)
//    [9.4e-10: ~2e-5 absolute on active corridor rows at |z| ~ 2e4, cf. hierarchy/stack.hpp];
//    Ipopt's own solution must meet its rows to 1e-7 (1 + |plan|_inf);
//  - dynamics of every returned plan: linear levels 1e-9 (1 + |plan|_inf) [8e-16] (condensing
//    computes z from (z_0, v), exact up to round-off); the nonlinear Child 1e-8 (1 + |plan|_inf)
//    [3e-9]: its z_i are NLP variables and the dynamics are equality constraints that the SQP solver
//    meets only to its feasibility tolerance (1e-8 (1 + |c|_inf), nlp-sqp's default), not by construction;
//  - Theorem 2's warm start on every row: 1e-9 (1 + |plan|_inf) [8e-17] (it is simulated: round-off
//    of the dynamics only; every inequality row holds with a margin).
#include <gtest/gtest.h>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "config/hierarchy.hpp"
#include "hierarchy/level.hpp"
#include "sets/controllable.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

json::Json example(const std::string& file) {
  return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/" + file);
}

double magnitude(const hierarchy::Plan& p) {
  return std::max(p.z.lpNorm<Eigen::Infinity>(), p.v.lpNorm<Eigen::Infinity>());
}

// ---------------------------------------------------------------------------------------------
// The paper's problem of one level for one request, written from eqs. (Parent)/(Child).
struct PaperProblem {
  struct Row {  // lo <= sum a_j y_j <= hi
    std::vector<std::pair<int, double>> a;
    double lo, hi;
    std::string what;
  };
  int n = 0, m = 0, N = 0, numBlocks = 0;
  bool top = true;
  std::vector<int> blockOf;
  const model::Model* nonlinear = nullptr;  // dynamics z_{i+1} = f(z_i, v_i) when set (else rows)
  std::vector<Row> rows;
  MatrixXd Q, R, P;
  VectorXd r, vss;
  // the parent's plan over the horizon and its gain (child only), to map a Plan to d
  MatrixXd zP, vP, KP;

  int z(int i, int c) const { return n * i + c; }
  int v(int i, int c) const { return n * (N + 1) + m * i + c; }
  int d(int b, int c) const { return n * (N + 1) + m * N + m * b + c; }
  int numVars() const { return n * (N + 1) + m * N + m * numBlocks; }
  int numDynamicsRows() const { return nonlinear ? n * N : 0; }

  double cost(const VectorXd& y) const {
    double J = 0.0;
    for (int i = 0; i <= N; ++i) {
      const VectorXd e = y.segment(z(i, 0), n) - r;
      J += e.dot((i < N ? Q : P) * e);
    }
    for (int i = 0; i < N; ++i) {
      const VectorXd e = y.segment(v(i, 0), m) - vss;
      J += e.dot(R * e);
    }
    return J;
  }
  VectorXd fromPlan(const hierarchy::Plan& p) const {
    VectorXd y(numVars());
    for (int i = 0; i <= N; ++i) y.segment(z(i, 0), n) = p.z.col(i);
    for (int i = 0; i < N; ++i) y.segment(v(i, 0), m) = p.v.col(i);
    for (int i = N - 1; i >= 0; --i) {  // d of a block from its first step
      const VectorXd di = top ? VectorXd(p.v.col(i)) : VectorXd(p.v.col(i) - vP.col(i) - KP * (p.z.col(i) - zP.col(i)));
      y.segment(d(blockOf[static_cast<size_t>(i)], 0), m) = di;
    }
    return y;
  }
  hierarchy::Plan toPlan(const VectorXd& y, long k) const {
    hierarchy::Plan p;
    p.k0 = k;
    p.z.resize(n, N + 1);
    p.v.resize(m, N);
    for (int i = 0; i <= N; ++i) p.z.col(i) = y.segment(z(i, 0), n);
    for (int i = 0; i < N; ++i) p.v.col(i) = y.segment(v(i, 0), m);
    return p;
  }
  // Largest violation over every row (equalities: |residual|) and where it occurs.
  std::pair<double, std::string> violation(const VectorXd& y) const {
    double worst = 0.0;
    std::string where = "none";
    auto take = [&](double e, const std::string& w) {
      if (e > worst) {
        worst = e;
        where = w;
      }
    };
    if (nonlinear) {
      auto data = nonlinear->createData();
      for (int i = 0; i < N; ++i) {
        nonlinear->calc(*data, y.segment(z(i, 0), n), y.segment(v(i, 0), m));
        take((y.segment(z(i + 1, 0), n) - data->xnext).lpNorm<Eigen::Infinity>(), "model2 i=" + std::to_string(i));
      }
    }
    for (const Row& row : rows) {
      double s = 0.0;
      for (const auto& [j, a] : row.a) s += a * y(j);
      take(std::max(row.lo - s, s - row.hi), row.what);
    }
    return {worst, where};
  }
};

int blockIndex(long k, int i, int r) { return static_cast<int>((k + i) / r - k / r); }

// Adds the rows H y_idx <= h, scaled to unit normals.
void addRows(PaperProblem& p, const MatrixXd& H, const VectorXd& h, const std::vector<int>& idx, const std::string& what) {
  for (Eigen::Index q = 0; q < H.rows(); ++q) {
    const double nrm = H.row(q).norm();
    const double s = nrm > 0 ? 1.0 / nrm : 1.0;
    PaperProblem::Row row{{}, -kInf, s * h(q), what + " row " + std::to_string(q)};
    for (size_t c = 0; c < idx.size(); ++c)
      if (H(q, static_cast<Eigen::Index>(c)) != 0.0) row.a.push_back({idx[c], s * H(q, static_cast<Eigen::Index>(c))});
    p.rows.push_back(std::move(row));
  }
}

PaperProblem paperProblem(const hierarchy::LevelSpec& s, const hierarchy::LevelRequest& req) {
  PaperProblem p;
  p.n = static_cast<int>(s.model->nx());
  p.m = static_cast<int>(s.model->nu());
  p.N = s.horizon;
  p.top = req.parent == nullptr;
  p.Q = s.Q;
  p.R = s.R;
  p.P = s.P;
  p.r = s.target;
  p.vss = s.vss;
  const int n = p.n, m = p.m, N = p.N;
  for (int i = 0; i < N; ++i) p.blockOf.push_back(blockIndex(req.k, i, s.blocking));
  p.numBlocks = p.blockOf.back() + 1;
  auto zIdx = [&](int i) {
    std::vector<int> v;
    for (int c = 0; c < n; ++c) v.push_back(p.z(i, c));
    return v;
  };
  auto vIdx = [&](int i) {
    std::vector<int> v;
    for (int c = 0; c < m; ++c) v.push_back(p.v(i, c));
    return v;
  };
  auto dIdx = [&](int b) {
    std::vector<int> v;
    for (int c = 0; c < m; ++c) v.push_back(p.d(b, c));
    return v;
  };
  // (initi)/(initi2): anchor - z_0 in E  <=>  H_E (-z_0) <= h_E - H_E anchor
  const sets::Polytope& E = s.tube.polytope;
  addRows(p, -E.H(), E.h() - E.H() * req.anchor, zIdx(0), "initi");
  // (model)/(model2)
  if (s.linear) {
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < n; ++c) {
        PaperProblem::Row row{{{p.z(i + 1, c), 1.0}}, 0.0, 0.0, "model i=" + std::to_string(i)};
        for (int j = 0; j < n; ++j)
          if (s.A(c, j) != 0.0) row.a.push_back({p.z(i, j), -s.A(c, j)});
        for (int j = 0; j < m; ++j)
          if (s.B(c, j) != 0.0) row.a.push_back({p.v(i, j), -s.B(c, j)});
        p.rows.push_back(std::move(row));
      }
  } else {
    p.nonlinear = s.model.get();
  }
  // (state): z_{i+1} in X
  for (int i = 0; i < N; ++i) addRows(p, s.X.H(), s.X.h(), zIdx(i + 1), "state i=" + std::to_string(i + 1));
  if (p.top) {
    for (int i = 0; i < N; ++i) {
      for (int c = 0; c < m; ++c)  // one input per block
        p.rows.push_back({{{p.v(i, c), 1.0}, {p.d(p.blockOf[static_cast<size_t>(i)], c), -1.0}}, 0.0, 0.0,
                          "block i=" + std::to_string(i)});
      addRows(p, s.V.H(), s.V.h(), vIdx(i), "input i=" + std::to_string(i));  // (input)
    }
    addRows(p, s.terminal->H(), s.terminal->h(), zIdx(N), "ter");  // (ter)
  } else {
    const hierarchy::LevelSpec& ps = *req.parentSpec;
    p.KP = ps.K;
    p.zP.resize(n, N + 1);
    p.vP.resize(m, N);
    for (int j = 0; j <= N; ++j) p.zP.col(j) = req.parent->state(req.k + j);
    for (int i = 0; i < N; ++i) p.vP.col(i) = req.parent->input(req.k + i);
    for (int i = 0; i < N; ++i) {
      // (input_increment): v_i - K_P z_i - d_b(i) = v^P_i - K_P z^P_i
      const VectorXd rhs = p.vP.col(i) - ps.K * p.zP.col(i);
      for (int c = 0; c < m; ++c) {
        PaperProblem::Row row{{{p.v(i, c), 1.0}, {p.d(p.blockOf[static_cast<size_t>(i)], c), -1.0}}, rhs(c), rhs(c),
                              "input_increment i=" + std::to_string(i)};
        for (int j = 0; j < n; ++j)
          if (ps.K(c, j) != 0.0) row.a.push_back({p.z(i, j), -ps.K(c, j)});
        p.rows.push_back(std::move(row));
      }
      // (child_nominal_input): v^P_i + d_b(i) in V_P  <=>  H d <= h - H v^P_i
      addRows(p, ps.V.H(), ps.V.h() - ps.V.H() * p.vP.col(i), dIdx(p.blockOf[static_cast<size_t>(i)]),
              "child_nominal_input i=" + std::to_string(i));
    }
    // (state2): z_j - z^P_j in E_P, j = 0..N
    const sets::Polytope& EP = ps.tube.polytope;
    for (int j = 0; j <= N; ++j) addRows(p, EP.H(), EP.h() + EP.H() * p.zP.col(j), zIdx(j), "state2 j=" + std::to_string(j));
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// PaperProblem as an Ipopt TNLP: constraints = [nonlinear dynamics; rows], sparse.
class PaperNlp final : public Ipopt::TNLP {
 public:
  using Index = Ipopt::Index;
  using Number = Ipopt::Number;
  PaperNlp(const PaperProblem& p, VectorXd y0) : p_(p), y0_(std::move(y0)) {
    const int n = p.n, m = p.m;
    if (p.nonlinear) {
      data_ = p.nonlinear->createData();
      fd_ = p.nonlinear->createData();
      for (int i = 0; i < p.N; ++i)
        for (int c = 0; c < n; ++c) {
          const int r = n * i + c;
          jr_.push_back(r), jc_.push_back(p.z(i + 1, c));
          for (int j = 0; j < n; ++j) jr_.push_back(r), jc_.push_back(p.z(i, j));
          for (int j = 0; j < m; ++j) jr_.push_back(r), jc_.push_back(p.v(i, j));
        }
    }
    linearStart_ = jr_.size();
    for (size_t q = 0; q < p.rows.size(); ++q)
      for (const auto& [j, a] : p.rows[q].a) {
        jr_.push_back(p.numDynamicsRows() + static_cast<int>(q));
        jc_.push_back(j);
        jv_.push_back(a);
      }
    // Hessian (lower triangle): the (z_i, v_i) block of every stage and z_N's block
    for (int i = 0; i <= p.N; ++i) {
      std::vector<int> idx;
      for (int c = 0; c < n; ++c) idx.push_back(p.z(i, c));
      if (i < p.N)
        for (int c = 0; c < m; ++c) idx.push_back(p.v(i, c));
      for (size_t a = 0; a < idx.size(); ++a)
        for (size_t b = 0; b <= a; ++b) hr_.push_back(idx[a]), hc_.push_back(idx[b]);
    }
  }
  Ipopt::SolverReturn status = Ipopt::UNASSIGNED;
  VectorXd y;

  bool get_nlp_info(Index& nv, Index& nc, Index& nnzJ, Index& nnzH, IndexStyleEnum& style) override {
    nv = p_.numVars();
    nc = p_.numDynamicsRows() + static_cast<Index>(p_.rows.size());
    nnzJ = static_cast<Index>(jr_.size());
    nnzH = static_cast<Index>(hr_.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index nv, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    for (Index j = 0; j < nv; ++j) xl[j] = -1e20, xu[j] = 1e20;
    for (int r = 0; r < p_.numDynamicsRows(); ++r) gl[r] = gu[r] = 0.0;
    for (size_t q = 0; q < p_.rows.size(); ++q) {
      const auto& row = p_.rows[q];
      gl[p_.numDynamicsRows() + q] = std::isfinite(row.lo) ? row.lo : -1e20;
      gu[p_.numDynamicsRows() + q] = std::isfinite(row.hi) ? row.hi : 1e20;
    }
    return true;
  }
  bool get_starting_point(Index nv, bool, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    for (Index j = 0; j < nv; ++j) x[j] = y0_(j);
    return true;
  }
  bool eval_f(Index nv, const Number* x, bool, Number& f) override {
    f = p_.cost(Eigen::Map<const VectorXd>(x, nv));
    return true;
  }
  bool eval_grad_f(Index nv, const Number* x, bool, Number* g) override {
    const Eigen::Map<const VectorXd> y(x, nv);
    Eigen::Map<VectorXd> grad(g, nv);
    grad.setZero();
    for (int i = 0; i <= p_.N; ++i)
      grad.segment(p_.z(i, 0), p_.n) = 2 * (i < p_.N ? p_.Q : p_.P) * (y.segment(p_.z(i, 0), p_.n) - p_.r);
    for (int i = 0; i < p_.N; ++i) grad.segment(p_.v(i, 0), p_.m) = 2 * p_.R * (y.segment(p_.v(i, 0), p_.m) - p_.vss);
    return true;
  }
  bool eval_g(Index nv, const Number* x, bool, Index, Number* g) override {
    const Eigen::Map<const VectorXd> y(x, nv);
    for (int i = 0; p_.nonlinear && i < p_.N; ++i) {
      p_.nonlinear->calc(*data_, y.segment(p_.z(i, 0), p_.n), y.segment(p_.v(i, 0), p_.m));
      for (int c = 0; c < p_.n; ++c) g[p_.n * i + c] = y(p_.z(i + 1, c)) - data_->xnext(c);
    }
    for (size_t q = 0; q < p_.rows.size(); ++q) {
      double s = 0.0;
      for (const auto& [j, a] : p_.rows[q].a) s += a * y(j);
      g[p_.numDynamicsRows() + q] = s;
    }
    return true;
  }
  bool eval_jac_g(Index nv, const Number* x, bool, Index, Index, Index* iRow, Index* jCol, Number* values) override {
    if (!values) {
      for (size_t e = 0; e < jr_.size(); ++e) iRow[e] = jr_[e], jCol[e] = jc_[e];
      return true;
    }
    const Eigen::Map<const VectorXd> y(x, nv);
    size_t e = 0;
    for (int i = 0; p_.nonlinear && i < p_.N; ++i) {
      p_.nonlinear->calcDiff(*data_, y.segment(p_.z(i, 0), p_.n), y.segment(p_.v(i, 0), p_.m));
      for (int c = 0; c < p_.n; ++c) {
        values[e++] = 1.0;
        for (int j = 0; j < p_.n; ++j) values[e++] = -data_->Fx(c, j);
        for (int j = 0; j < p_.m; ++j) values[e++] = -data_->Fu(c, j);
      }
    }
    for (size_t q = 0; q < jv_.size(); ++q) values[linearStart_ + q] = jv_[q];
    return true;
  }
  bool eval_h(Index nv, const Number* x, bool, Number sigma, Index, const Number* lambda, bool, Index, Index* iRow,
              Index* jCol, Number* values) override {
    if (!values) {
      for (size_t e = 0; e < hr_.size(); ++e) iRow[e] = hr_[e], jCol[e] = hc_[e];
      return true;
    }
    const Eigen::Map<const VectorXd> y(x, nv);
    const int n = p_.n, m = p_.m;
    size_t e = 0;
    for (int i = 0; i <= p_.N; ++i) {
      const int k = i < p_.N ? n + m : n;
      MatrixXd Hs = MatrixXd::Zero(k, k);
      Hs.topLeftCorner(n, n) = 2 * sigma * (i < p_.N ? p_.Q : p_.P);
      if (i < p_.N) Hs.bottomRightCorner(m, m) = 2 * sigma * p_.R;
      if (p_.nonlinear && i < p_.N) {
        // - sum_c lambda_c d2 f_c / d(z, v)2, central differences of the exact Jacobians
        const Eigen::Map<const VectorXd> lam(lambda + n * i, n);
        VectorXd zv(n + m);
        zv << y.segment(p_.z(i, 0), n), y.segment(p_.v(i, 0), m);
        MatrixXd Hf(n + m, n + m);
        for (int j = 0; j < n + m; ++j) {
          const double h = 1e-5 * std::max(1.0, std::abs(zv(j)));
          VectorXd a = zv, b = zv;
          a(j) += h;
          b(j) -= h;
          p_.nonlinear->calcDiff(*fd_, a.head(n), a.tail(m));
          VectorXd ga(n + m);
          ga << fd_->Fx.transpose() * lam, fd_->Fu.transpose() * lam;
          p_.nonlinear->calcDiff(*fd_, b.head(n), b.tail(m));
          VectorXd gb(n + m);
          gb << fd_->Fx.transpose() * lam, fd_->Fu.transpose() * lam;
          Hf.col(j) = (ga - gb) / (2 * h);
        }
        Hs -= 0.5 * (Hf + Hf.transpose());
      }
      for (int a = 0; a < k; ++a)
        for (int b = 0; b <= a; ++b) values[e++] = Hs(a, b);
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn st, Index nv, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status = st;
    y = Eigen::Map<const VectorXd>(x, nv);
  }

 private:
  const PaperProblem& p_;
  VectorXd y0_;
  std::unique_ptr<model::ModelData> data_, fd_;
  std::vector<Index> jr_, jc_, hr_, hc_;
  std::vector<double> jv_;
  size_t linearStart_ = 0;
};

struct IpoptSolution {
  bool ok = false;
  int status = 0;
  VectorXd y;
};

IpoptSolution solveWithIpopt(const PaperProblem& p, const VectorXd& y0) {
  PaperNlp* raw = new PaperNlp(p, y0);
  Ipopt::SmartPtr<Ipopt::TNLP> nlp = raw;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", 1e-10);
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);  // no relaxed rows: the optimum is feasible
  app->Options()->SetIntegerValue("max_iter", 3000);
  app->Options()->SetStringValue("jac_d_constant", "yes");
  if (!p.nonlinear) {
    app->Options()->SetStringValue("jac_c_constant", "yes");
    app->Options()->SetStringValue("hessian_constant", "yes");
  }
  IpoptSolution s;
  if (app->Initialize() != Ipopt::Solve_Succeeded) return s;
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(nlp);
  s.status = static_cast<int>(st);
  s.ok = st == Ipopt::Solve_Succeeded;
  s.y = raw->y;
  return s;
}

// A starting point that knows nothing of pcmpc: the anchor (top) or the parent's plan with
// Delta v = 0 (the paper's warm-start idea for the Child).
VectorXd initialGuess(const PaperProblem& p, const hierarchy::LevelRequest& req) {
  VectorXd y = VectorXd::Zero(p.numVars());
  for (int i = 0; i <= p.N; ++i) y.segment(p.z(i, 0), p.n) = p.top ? req.anchor : VectorXd(p.zP.col(i));
  for (int i = 0; i < p.N; ++i) y.segment(p.v(i, 0), p.m) = p.top ? p.vss : VectorXd(p.vP.col(i));
  if (p.top)
    for (int b = 0; b < p.numBlocks; ++b) y.segment(p.d(b, 0), p.m) = p.vss;
  return y;
}

// ---------------------------------------------------------------------------------------------
// Comparison of one request; every measured number is printed for the record.
struct Measured {
  double cost = 0, plan = 0, rows = 0, dynamics = 0;
};
struct Worst {
  Measured m;
  void take(const Measured& x) {
    m.cost = std::max(m.cost, x.cost);
    m.plan = std::max(m.plan, x.plan);
    m.rows = std::max(m.rows, x.rows);
    m.dynamics = std::max(m.dynamics, x.dynamics);
  }
  void print(const char* name) const {
    std::printf("[formulation] %s: max rel. cost diff %.3g, max plan diff / (1+|z|) %.3g, "
                "max row violation of pcmpc's plan / (1+|plan|) %.3g, max dynamics residual / (1+|plan|) %.3g\n",
                name, m.cost, m.plan, m.rows, m.dynamics);
  }
};

// Every returned plan satisfies its dynamics (paper eqs. model/model2).
double dynamicsResidual(const hierarchy::LevelSpec& s, const hierarchy::Plan& p) {
  double res = 0.0;
  auto data = s.model->createData();
  for (int i = 0; i + 1 < p.z.cols(); ++i) {
    VectorXd next;
    if (s.linear) {
      next = s.A * p.z.col(i) + s.B * p.v.col(i);
    } else {
      s.model->calc(*data, p.z.col(i), p.v.col(i));
      next = data->xnext;
    }
    res = std::max(res, (p.z.col(i + 1) - next).lpNorm<Eigen::Infinity>());
  }
  return res / (1.0 + magnitude(p));
}

constexpr double kCostTol = 1e-6, kPlanTol = 1e-6, kRowTol = 1e-6, kLinearDynTol = 1e-9, kNonlinearDynTol = 1e-8;

// Solves the request with pcmpc and with Ipopt on the independent formulation, and compares.
Measured compareWithPaper(hierarchy::Level& level, const hierarchy::LevelRequest& req, const std::string& label,
                          hierarchy::Plan* out = nullptr) {
  SCOPED_TRACE(label);
  Measured me;
  const hierarchy::LevelSpec& s = level.spec();
  const hierarchy::LevelResult res = level.solve(req);
  const PaperProblem pp = paperProblem(s, req);
  const IpoptSolution ip = solveWithIpopt(pp, initialGuess(pp, req));
  const auto ownViol = pp.violation(ip.y);
  EXPECT_TRUE(res.solved) << "pcmpc: " << res.describe() << "; Ipopt on the paper's problem: status " << ip.status
                          << ", cost " << pp.cost(ip.y) << ", worst row " << ownViol.second << " by " << ownViol.first;
  EXPECT_TRUE(ip.ok) << "Ipopt status " << ip.status;
  if (!res.solved || !ip.ok) return me;
  if (out) *out = res.plan;
  const hierarchy::Plan ipPlan = pp.toPlan(ip.y, req.k);
  EXPECT_LE(ownViol.first, 1e-7 * (1.0 + magnitude(ipPlan))) << "Ipopt's own solution, at " << ownViol.second;
  const double Jip = pp.cost(ip.y);
  const VectorXd ypc = pp.fromPlan(res.plan);
  const double Jpc = pp.cost(ypc);
  me.cost = std::abs(Jpc - Jip) / std::max(1.0, std::abs(Jip));
  EXPECT_LE(me.cost, kCostTol) << "cost pcmpc " << Jpc << " paper/Ipopt " << Jip;
  const double scale = 1.0 + ipPlan.z.lpNorm<Eigen::Infinity>();
  const double dz = (res.plan.z - ipPlan.z).lpNorm<Eigen::Infinity>() / scale;
  const double dv = (res.plan.v - ipPlan.v).lpNorm<Eigen::Infinity>() / scale;
  me.plan = std::max(dz, dv);
  EXPECT_LE(dz, kPlanTol) << "state plans differ";
  EXPECT_LE(dv, kPlanTol) << "input plans differ";
  const auto viol = pp.violation(ypc);
  me.rows = viol.first / (1.0 + magnitude(res.plan));
  EXPECT_LE(me.rows, kRowTol) << "pcmpc's plan violates the paper's row " << viol.second << " by " << viol.first;
  me.dynamics = dynamicsResidual(s, res.plan);
  EXPECT_LE(me.dynamics, s.linear ? kLinearDynTol : kNonlinearDynTol) << "dynamics residual of the returned plan";
  std::printf("[formulation]   %s: k=%ld N=%d rows=%zu cost %.10g (Ipopt %.10g) rel %.2g, plan %.2g, rows %.2g, dyn %.2g\n",
              label.c_str(), req.k, pp.N, pp.rows.size(), Jpc, Jip, me.cost, me.plan, me.rows, me.dynamics);
  return me;
}

hierarchy::LevelRequest topRequest(long k, const VectorXd& anchor) {
  hierarchy::LevelRequest r;
  r.k = k;
  r.anchor = anchor;
  return r;
}
hierarchy::LevelRequest childRequest(long k, const VectorXd& anchor, const VectorXd& warm, const hierarchy::Plan& parent,
                                     const hierarchy::LevelSpec& parentSpec) {
  hierarchy::LevelRequest r;
  r.k = k;
  r.anchor = anchor;
  r.warmStartState = warm;
  r.parent = &parent;
  r.parentSpec = &parentSpec;
  return r;
}
VectorXd vertex(const sets::Polytope& S, int j) {
  const MatrixXd V = S.vertices();
  return V.col(j % V.cols());
}
VectorXd vec2(double a, double b) { return (VectorXd(2) << a, b).finished(); }

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST(Formulation, Cs1ParentAgreesWithThePaperProblemSolvedWithIpopt) {
  auto s = config::loadSetup(example("cs1-linear.json"), "", {"parent-child"});
  hierarchy::Level parent = s.controllers[0].controller->level(1);
  ASSERT_TRUE(parent.spec().terminal.has_value());
  Worst w;
  // k = 0, 3 (end of a block), 2, 5, 7 (partial first blocks of 4), anchors far and near the target
  const std::vector<std::pair<long, VectorXd>> cases = {
      {0, vec2(2700, 0)}, {3, vec2(2700, -3)}, {2, vec2(2650, -20)}, {5, vec2(1200, -30)}, {7, vec2(150, 4)}};
  for (const auto& [k, x] : cases) w.take(compareWithPaper(parent, topRequest(k, x), "cs1 parent"));
  w.print("cs1 parent");
}

TEST(Formulation, Cs1ChildUnderAParentPlanAgreesWithThePaperProblemSolvedWithIpopt) {
  auto s = config::loadSetup(example("cs1-linear.json"), "", {"parent-child"});
  hierarchy::Level parent = s.controllers[0].controller->level(1);
  hierarchy::Level child = s.controllers[0].controller->level(0);
  const sets::Polytope& EP = parent.spec().tube.polytope;
  const sets::Polytope& EC = child.spec().tube.polytope;
  Worst w;
  for (const auto& [k0, x0] : std::vector<std::pair<long, VectorXd>>{{0, vec2(2700, 0)}, {2, vec2(2650, -20)}}) {
    const auto rp = parent.solve(topRequest(k0, x0));
    ASSERT_TRUE(rp.solved) << rp.describe();
    // at k0 from x0 (z^C_0 = x0 is in the corridor by the parent's eq. initi)
    w.take(compareWithPaper(child, childRequest(k0, x0, x0, rp.plan, parent.spec()), "cs1 child at k0"));
    // a parent plan 3 steps old, x != z: z inside the corridor off its centre, x inside E_C off z
    for (int j = 0; j < 3; ++j) {
      const long k = k0 + 3;
      const VectorXd zc = rp.plan.state(k) + 0.6 * vertex(EP, j);
      const VectorXd x = zc + 0.7 * vertex(EC, j + 1);
      w.take(compareWithPaper(child, childRequest(k, x, zc, rp.plan, parent.spec()), "cs1 child, parent plan 3 steps old"));
    }
  }
  w.print("cs1 child");
}

TEST(Formulation, ThreeLevelIntermediateLevelAgreesWithThePaperProblemSolvedWithIpopt) {
  auto s = config::loadSetup(example("three-level.json"), "", {"three-level"});
  auto& stack = *s.controllers[0].controller;
  ASSERT_EQ(stack.numLevels(), 3);
  hierarchy::Level top = stack.level(2);
  hierarchy::Level mid = stack.level(1);
  const sets::Polytope& E2 = top.spec().tube.polytope;
  const sets::Polytope& E1 = mid.spec().tube.polytope;
  const auto rp = top.solve(topRequest(0, s.simulation.x0));
  ASSERT_TRUE(rp.solved) << rp.describe();
  Worst w;
  // k = 0 with the start itself; k = 3 (partial block of 4) with a parent plan 3 steps old, the
  // anchor (the Child's prediction) off the centre of both tubes
  w.take(compareWithPaper(mid, childRequest(0, s.simulation.x0, s.simulation.x0, rp.plan, top.spec()), "three-level mid at k0"));
  for (int j = 0; j < 2; ++j) {
    const VectorXd z0 = rp.plan.state(3) + 0.5 * vertex(E2, j);
    const VectorXd anchor = z0 + 0.6 * vertex(E1, j + 2);
    w.take(compareWithPaper(mid, childRequest(3, anchor, z0, rp.plan, top.spec()), "three-level mid, parent plan 3 steps old"));
  }
  w.print("three-level intermediate");
}

TEST(Formulation, Cs1SecondaryAgreesWithThePaperProblemSolvedWithIpopt) {
  auto s = config::loadSetup(example("cs1-linear.json"), "", {"parent-child"});
  const hierarchy::Level* sec = s.controllers[0].controller->secondary();
  ASSERT_NE(sec, nullptr);
  hierarchy::Level secondary = *sec;
  ASSERT_TRUE(secondary.spec().terminal.has_value());
  Worst w;
  // anchors outside E_C (|e| <= [9.1, 3.5]) so that z_0 != 0, inside the secondary's feasible region
  for (const auto& [k, x] : std::vector<std::pair<long, VectorXd>>{
           {0, vec2(20, -5)}, {1, vec2(-15, 4)}, {4, vec2(35, -6)}, {7, vec2(60, -8)}, {3, vec2(10, 3)}})
    w.take(compareWithPaper(secondary, topRequest(k, x), "cs1 secondary"));
  w.print("cs1 secondary");
}

TEST(Formulation, Cs2NonlinearChildAgreesWithThePaperProblemSolvedWithIpopt) {
  auto s = config::loadSetup(example("cs2-nonlinear.json"), "", {"parent-child"});
  hierarchy::Level parent = s.controllers[0].controller->level(1);
  hierarchy::Level child = s.controllers[0].controller->level(0);
  ASSERT_FALSE(child.spec().linear);
  const sets::Polytope& EP = parent.spec().tube.polytope;
  const sets::Polytope& EC = child.spec().tube.polytope;
  // Two parent plans. (a) From near x0 = [4 pi/3, 4 pi/3]: x0 itself lies on the boundary of the
  // Parent's feasible set (x0 (-) E_P touches a facet of X_P to ~1e-11: Ipopt reaches only
  // "acceptable" there and pcmpc's active-set QP reports a numerical failure), so start 0.1 % inside.
  // There the Child's problem at k = 0 is infeasible for pcmpc and for Ipopt alike (the model error
  // sin z1 - 0.46 z1 far exceeds the Parent tube's design bound 0.4), so the Child is asked 3 steps
  // later only. (b) From a state nearer the origin, at k0 = 1, the Child at k0 and k0 + 3.
  Worst w;
  for (const auto& [k0, x0, childAtK0] :
       std::vector<std::tuple<long, VectorXd, bool>>{{0, (1 - 1e-3) * s.simulation.x0, false}, {1, vec2(1.5, -1.0), true}}) {
    const auto rp = parent.solve(topRequest(k0, x0));
    ASSERT_TRUE(rp.solved) << rp.describe();
    EXPECT_LE(dynamicsResidual(parent.spec(), rp.plan), kLinearDynTol);
    if (childAtK0) w.take(compareWithPaper(child, childRequest(k0, x0, x0, rp.plan, parent.spec()), "cs2 child at k0"));
    for (int j = 0; j < 2; ++j) {
      const VectorXd zc = rp.plan.state(k0 + 3) + 0.5 * vertex(EP, j);
      const VectorXd x = zc + 0.6 * vertex(EC, j + 1);
      w.take(compareWithPaper(child, childRequest(k0 + 3, x, zc, rp.plan, parent.spec()), "cs2 child, parent plan 3 steps old"));
    }
  }
  w.print("cs2 nonlinear child");
}

// Where the terminal constraint (ter) binds: anchors at 98 % of the secondary's feasible region along
// several rays (one ray-shooting LP each on the same sets: z_{i+1} = A z_i + B v_i, z_i in X for
// i = 1..N, v_i in V, z_N in Z^f, x in {z_0} (+) E), beyond what N - 1 steps reach.
TEST(Formulation, Cs1SecondaryAtTheEdgeOfItsFeasibleRegionAgreesWithThePaperProblemSolvedWithIpopt) {
  auto s = config::loadSetup(example("cs1-linear.json"), "", {"parent-child"});
  const hierarchy::Level* sec = s.controllers[0].controller->secondary();
  ASSERT_NE(sec, nullptr);
  hierarchy::Level secondary = *sec;
  const hierarchy::LevelSpec& sp = secondary.spec();
  ASSERT_TRUE(sp.terminal.has_value());
  sets::LinearMpcSpec ms;
  ms.A = sp.A;
  ms.B = sp.B;
  ms.horizon = sp.horizon;
  ms.blocking = sp.blocking;
  ms.stateSet = sp.X;
  ms.inputSet = sp.V;
  ms.terminalSet = sp.terminal;
  ms.initialTube = sp.tube.polytope;
  sets::LinearMpcSpec shorter = ms;
  shorter.horizon = sp.horizon - 1;
  Worst w;
  int beyondShorter = 0;
  for (const VectorXd& d : {vec2(1, 0), vec2(1, -0.2), vec2(-1, 0.5), vec2(0, 1), vec2(1, 0.1)}) {
    const sets::RayResult ray = sets::rayShoot(ms, sp.target, d);
    ASSERT_TRUE(ray.feasible && !ray.capped) << d.transpose();
    const VectorXd x = sp.target + 0.98 * ray.t * d;
    beyondShorter += sets::rayShoot(shorter, sp.target, d).t < 0.98 * ray.t;
    w.take(compareWithPaper(secondary, topRequest(0, x), "cs1 secondary at the edge"));
  }
  EXPECT_GE(beyondShorter, 3) << "the anchors should need the whole horizon";
  w.print("cs1 secondary at the edge");
}

// Theorem 2 with its premise: the measured state is not the prediction (a disturbance at a vertex
// of W acted), the Parent is not re-solved, and the warm start (the Child's own model from
// z_{k|k-1} under the parent's ancillary law) satisfies every row of the paper's problem.
TEST(Formulation, Theorem2WarmStartSatisfiesEveryPaperRowAfterADisturbanceUnderAnOldParentPlan) {
  auto s = config::loadSetup(example("cs1-linear.json"), "", {"parent-child"});
  hierarchy::Level parent = s.controllers[0].controller->level(1);
  hierarchy::Level child = s.controllers[0].controller->level(0);
  const sets::Polytope& EC = child.spec().tube.polytope;
  const MatrixXd Wv = s.system.W.vertices();
  VectorXd x = s.simulation.x0;
  const auto rp = parent.solve(topRequest(0, x));
  ASSERT_TRUE(rp.solved) << rp.describe();
  auto rc = child.solve(childRequest(0, x, x, rp.plan, parent.spec()));
  ASSERT_TRUE(rc.solved) << rc.describe();
  hierarchy::Plan plan = rc.plan;
  for (long k = 1; k <= 4; ++k) {
    SCOPED_TRACE("k = " + std::to_string(k));
    const VectorXd u = child.ancillaryInput(plan.input(k - 1), x, plan.state(k - 1));
    const VectorXd w = Wv.col((k - 1) % Wv.cols());
    ASSERT_GT(w.lpNorm<Eigen::Infinity>(), 0.0);
    x = s.system.model->step(x, u) + w;
    const VectorXd zPred = plan.state(k);
    EXPECT_GT((x - zPred).lpNorm<Eigen::Infinity>(), 1e-3) << "the premise needs x_k != z_{k|k-1}";
    EXPECT_LE(EC.distance(x - zPred), 1e-9 * (1.0 + x.lpNorm<Eigen::Infinity>())) << "x_k - z_{k|k-1} must lie in E_C";
    const auto req = childRequest(k, x, zPred, rp.plan, parent.spec());
    const hierarchy::Plan ws = child.warmStart(req);
    const PaperProblem pp = paperProblem(child.spec(), req);
    const auto viol = pp.violation(pp.fromPlan(ws));
    const double rel = viol.first / (1.0 + magnitude(ws));
    std::printf("[formulation] Theorem 2, k=%ld: |x - z_{k|k-1}|_inf %.3g, warm start's worst row %s, %.3g relative\n", k,
                (x - zPred).lpNorm<Eigen::Infinity>(), viol.second.c_str(), rel);
    EXPECT_LE(rel, 1e-9) << "warm start violates the paper's row " << viol.second << " by " << viol.first;
    rc = child.solve(req);
    ASSERT_TRUE(rc.solved) << rc.describe();
    EXPECT_LE(dynamicsResidual(child.spec(), rc.plan), kLinearDynTol);
    plan = rc.plan;
  }
}
