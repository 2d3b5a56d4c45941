#include "model/continuous.hpp"

#include <cvodes/cvodes.h>

#include <algorithm>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "util/error.hpp"
#include "util/shape.hpp"

namespace pcmpc::model {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// Structure of a discretised model: its linearisation at the origin (x+ = A x + g(x) + B u).
LinearStructure structureAtOrigin(const Model& m) {
  const auto [A, B] = m.linearize(VectorXd::Zero(m.nx()), VectorXd::Zero(m.nu()));
  return {A, B, false};
}

struct CvodesData final : ModelData {
  CvodesData(const ContinuousModel& m, const CvodesOptions& opt)
      : ModelData(m.nx(), m.nu()), model(m), fx(m.nx(), m.nx()), fu(m.nx(), m.nu()), options(opt) {
    const sunindextype n = static_cast<sunindextype>(m.nx());
    if (SUNContext_Create(nullptr, &ctx) != 0) throw NumericalError("CVODES: cannot create a SUNContext");
    y = N_VNew_Serial(n, ctx);
    N_VConst(0.0, y);
    mem = CVodeCreate(opt.method == CvodesOptions::Method::Adams ? CV_ADAMS : CV_BDF, ctx);
    if (!mem || CVodeInit(mem, &CvodesData::rhsFn, 0.0, y) != CV_SUCCESS) throw NumericalError("CVODES: CVodeInit failed");
    CVodeSStolerances(mem, opt.relTol, opt.absTol);
    CVodeSetMaxNumSteps(mem, opt.maxSteps);
    A = SUNDenseMatrix(n, n, ctx);
    LS = SUNLinSol_Dense(y, A, ctx);
    CVodeSetLinearSolver(mem, LS, A);
    CVodeSetJacFn(mem, &CvodesData::jacFn);
    CVodeSetUserData(mem, this);
    ns = static_cast<int>(m.nx() + m.nu());
    yS = N_VCloneVectorArray(ns, y);
    for (int j = 0; j < ns; ++j) N_VConst(0.0, yS[j]);
  }
  ~CvodesData() override {
    N_VDestroyVectorArray(yS, ns);
    CVodeFree(&mem);
    SUNLinSolFree(LS);
    SUNMatDestroy(A);
    N_VDestroy(y);
    SUNContext_Free(&ctx);
  }
  CvodesData(const CvodesData&) = delete;
  CvodesData& operator=(const CvodesData&) = delete;

  static int rhsFn(realtype, N_Vector yv, N_Vector ydot, void* ud) {
    auto* d = static_cast<CvodesData*>(ud);
    d->xtmp = Eigen::Map<const VectorXd>(N_VGetArrayPointer(yv), d->xtmp.size());
    d->model.rhs(d->xtmp, d->u, d->ftmp);
    Eigen::Map<VectorXd>(N_VGetArrayPointer(ydot), d->ftmp.size()) = d->ftmp;
    return d->ftmp.allFinite() ? 0 : 1;
  }
  static int jacFn(realtype, N_Vector yv, N_Vector, SUNMatrix J, void* ud, N_Vector, N_Vector, N_Vector) {
    auto* d = static_cast<CvodesData*>(ud);
    d->xtmp = Eigen::Map<const VectorXd>(N_VGetArrayPointer(yv), d->xtmp.size());
    d->model.jacobians(d->xtmp, d->u, d->fx, d->fu);
    for (Index i = 0; i < d->fx.rows(); ++i)
      for (Index j = 0; j < d->fx.cols(); ++j) SM_ELEMENT_D(J, i, j) = d->fx(i, j);
    return 0;
  }
  // dS_j/dt = f_x S_j + df/dp_j, with p = (x0, u): df/dp_j = 0 for x0 seeds, f_u e_j for u seeds
  static int sensFn(int Ns, realtype, N_Vector yv, N_Vector, N_Vector* ySv, N_Vector* ySdot, void* ud, N_Vector, N_Vector) {
    auto* d = static_cast<CvodesData*>(ud);
    const Index n = d->xtmp.size();
    d->xtmp = Eigen::Map<const VectorXd>(N_VGetArrayPointer(yv), n);
    d->model.jacobians(d->xtmp, d->u, d->fx, d->fu);
    for (int j = 0; j < Ns; ++j) {
      Eigen::Map<VectorXd> out(N_VGetArrayPointer(ySdot[j]), n);
      out.noalias() = d->fx * Eigen::Map<const VectorXd>(N_VGetArrayPointer(ySv[j]), n);
      if (j >= n) out += d->fu.col(j - n);
    }
    return 0;
  }

  void integrate(const VectorXd& x0, const VectorXd& u0, double Ts, bool sens) {
    u = u0;
    Eigen::Map<VectorXd>(N_VGetArrayPointer(y), x0.size()) = x0;
    if (CVodeReInit(mem, 0.0, y) != CV_SUCCESS) throw NumericalError("CVODES: CVodeReInit failed");
    if (sens) {
      for (int j = 0; j < ns; ++j) {
        N_VConst(0.0, yS[j]);
        if (j < x0.size()) N_VGetArrayPointer(yS[j])[j] = 1.0;  // seed [I | 0]
      }
      if (!sensInit) {
        if (CVodeSensInit(mem, ns, CV_SIMULTANEOUS, &CvodesData::sensFn, yS) != CV_SUCCESS)
          throw NumericalError("CVODES: CVodeSensInit failed");
        CVodeSensEEtolerances(mem);
        CVodeSetSensErrCon(mem, options.sensitivityErrorControl ? SUNTRUE : SUNFALSE);
        sensInit = true;
      } else if (CVodeSensReInit(mem, CV_SIMULTANEOUS, yS) != CV_SUCCESS) {
        throw NumericalError("CVODES: CVodeSensReInit failed");
      }
      sensOn = true;
    } else if (sensOn) {
      CVodeSensToggleOff(mem);
      sensOn = false;
    }
    realtype t = 0.0;
    const int rc = CVode(mem, Ts, y, &t, CV_NORMAL);
    if (rc < 0) throw NumericalError("CVODES: integration of " + model.name() + " failed (flag " + std::to_string(rc) + ")");
    xnext = Eigen::Map<const VectorXd>(N_VGetArrayPointer(y), x0.size());
    if (sens) {
      CVodeGetSens(mem, &t, yS);
      for (int j = 0; j < ns; ++j) {
        const Eigen::Map<const VectorXd> col(N_VGetArrayPointer(yS[j]), x0.size());
        if (j < x0.size())
          Fx.col(j) = col;
        else
          Fu.col(j - x0.size()) = col;
      }
    }
  }

  const ContinuousModel& model;
  VectorXd u;
  MatrixXd fx, fu;
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  N_Vector* yS = nullptr;
  void* mem = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  int ns = 0;
  bool sensInit = false, sensOn = false;
  CvodesOptions options;
};

class CvodesModel final : public Model {
 public:
  CvodesModel(std::shared_ptr<const ContinuousModel> m, double Ts, const CvodesOptions& o) : m_(std::move(m)), Ts_(Ts), opt_(o) {
    if (!(Ts > 0)) throw Error("CVODES discretisation: the sampling time must be positive");
    structure_ = structureAtOrigin(*this);
  }
  Index nx() const override { return m_->nx(); }
  Index nu() const override { return m_->nu(); }
  std::string name() const override { return m_->name() + " (CVODES, Ts=" + std::to_string(Ts_) + ")"; }
  double samplingTime() const override { return Ts_; }
  std::unique_ptr<ModelData> createData() const override { return std::make_unique<CvodesData>(*m_, opt_); }
  void calc(ModelData& d, const VectorXd& x, const VectorXd& u) const override { data(d).integrate(x, u, Ts_, false); }
  void calcDiff(ModelData& d, const VectorXd& x, const VectorXd& u) const override { data(d).integrate(x, u, Ts_, true); }
  JacobianKind jacobianKind() const override { return JacobianKind::Analytic; }
  std::optional<LinearStructure> structure() const override { return structure_; }

 private:
  static CvodesData& data(ModelData& d) {
    auto* c = dynamic_cast<CvodesData*>(&d);
    if (!c) throw Error("CVODES model: the data object was not created by this model's createData()");
    return *c;
  }
  std::shared_ptr<const ContinuousModel> m_;
  double Ts_;
  CvodesOptions opt_;
  std::optional<LinearStructure> structure_;
};

class Rk4Model final : public Model {
 public:
  Rk4Model(std::shared_ptr<const ContinuousModel> m, double Ts, int sub) : m_(std::move(m)), Ts_(Ts), sub_(sub) {
    if (!(Ts > 0) || sub < 1) throw Error("RK4 discretisation: Ts must be positive and substeps at least 1");
    structure_ = structureAtOrigin(*this);
  }
  Index nx() const override { return m_->nx(); }
  Index nu() const override { return m_->nu(); }
  std::string name() const override { return m_->name() + " (RK4 x" + std::to_string(sub_) + ", Ts=" + std::to_string(Ts_) + ")"; }
  double samplingTime() const override { return Ts_; }
  void calc(ModelData& d, const VectorXd& x, const VectorXd& u) const override { run(d, x, u, false); }
  void calcDiff(ModelData& d, const VectorXd& x, const VectorXd& u) const override { run(d, x, u, true); }
  JacobianKind jacobianKind() const override { return JacobianKind::Analytic; }
  std::optional<LinearStructure> structure() const override { return structure_; }

 private:
  // RK4 on (x, S) with S = [dx/dx0, dx/du], dS/dt = f_x S + [0, f_u].
  void run(ModelData& d, const VectorXd& x0, const VectorXd& u, bool sens) const {
    const Index n = nx(), m = nu();
    const double h = Ts_ / sub_;
    VectorXd x = x0, k1(n), k2(n), k3(n), k4(n);
    MatrixXd S = MatrixXd::Zero(n, n + m), fx, fu;
    S.leftCols(n).setIdentity();
    auto f = [&](const VectorXd& xs, const MatrixXd& Ss, VectorXd& k, MatrixXd& K) {
      m_->rhs(xs, u, k);
      if (!sens) return;
      m_->jacobians(xs, u, fx, fu);
      K = fx * Ss;
      K.rightCols(m) += fu;
    };
    MatrixXd K1, K2, K3, K4;
    for (int s = 0; s < sub_; ++s) {
      f(x, S, k1, K1);
      f(x + 0.5 * h * k1, sens ? MatrixXd(S + 0.5 * h * K1) : S, k2, K2);
      f(x + 0.5 * h * k2, sens ? MatrixXd(S + 0.5 * h * K2) : S, k3, K3);
      f(x + h * k3, sens ? MatrixXd(S + h * K3) : S, k4, K4);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      if (sens) S += h / 6 * (K1 + 2 * K2 + 2 * K3 + K4);
    }
    d.xnext = x;
    if (sens) {
      d.Fx = S.leftCols(n);
      d.Fu = S.rightCols(m);
    }
  }
  std::shared_ptr<const ContinuousModel> m_;
  double Ts_;
  int sub_;
  std::optional<LinearStructure> structure_;
};

}  // namespace

std::unique_ptr<Model> makeCvodesModel(std::shared_ptr<const ContinuousModel> m, double Ts, const CvodesOptions& opt) {
  return std::make_unique<CvodesModel>(std::move(m), Ts, opt);
}

std::unique_ptr<Model> makeRk4Model(std::shared_ptr<const ContinuousModel> m, double Ts, int substeps) {
  return std::make_unique<Rk4Model>(std::move(m), Ts, substeps);
}

}  // namespace pcmpc::model
