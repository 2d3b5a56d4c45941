#pragma once
// Continuous-time models dx/dt = f(x, u) and their zero-order-hold discretisations:
// CVODES with forward sensitivities (exact discrete Jacobians), and fixed-step RK4 for comparison.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <unsupported/Eigen/AutoDiff>

#include "model/model.hpp"

namespace pcmpc::model {

class ContinuousModel {
 public:
  virtual ~ContinuousModel() = default;
  virtual Eigen::Index nx() const = 0;
  virtual Eigen::Index nu() const = 0;
  virtual std::string name() const = 0;
  virtual void rhs(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::VectorXd& xdot) const = 0;
  /// df/dx (nx x nx) and df/du (nx x nu).
  virtual void jacobians(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::MatrixXd& fx, Eigen::MatrixXd& fu) const = 0;
};

/// Write `dynamics` once as a template; Jacobians come from Eigen's AutoDiff (fixed size).
template <class Derived, int NX, int NU>
class AutoDiffContinuousModel : public ContinuousModel {
 public:
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, NX + NU, 1>>;
  Eigen::Index nx() const override { return NX; }
  Eigen::Index nu() const override { return NU; }
  void rhs(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::VectorXd& xdot) const override {
    Eigen::Matrix<double, NX, 1> out;
    self().dynamics(Eigen::Matrix<double, NX, 1>(x), Eigen::Matrix<double, NU, 1>(u), out);
    xdot = out;
  }
  void jacobians(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::MatrixXd& fx, Eigen::MatrixXd& fu) const override {
    Eigen::Matrix<AD, NX, 1> xa;
    Eigen::Matrix<AD, NU, 1> ua;
    for (int i = 0; i < NX; ++i) xa(i) = AD(x(i), NX + NU, i);
    for (int i = 0; i < NU; ++i) ua(i) = AD(u(i), NX + NU, NX + i);
    Eigen::Matrix<AD, NX, 1> out;
    self().dynamics(xa, ua, out);
    fx.resize(NX, NX);
    fu.resize(NX, NU);
    for (int i = 0; i < NX; ++i) {
      const auto& g = out(i).derivatives();
      for (int j = 0; j < NX; ++j) fx(i, j) = g.size() ? g(j) : 0.0;
      for (int j = 0; j < NU; ++j) fu(i, j) = g.size() ? g(NX + j) : 0.0;
    }
  }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

struct CvodesOptions {
  double relTol = 1e-10, absTol = 1e-10;
  long maxSteps = 100000;
};

/// x+ = x(Ts) of dx/dt = f(x, u), u held constant (zero-order hold), by CVODES (BDF, dense
/// Newton). calcDiff adds forward sensitivities for the seeds [I | 0] (dx(Ts)/dx0) and [0 | e_j]
/// (dx(Ts)/du_j). Each ModelData owns its integrator, re-initialised (not re-created) per step.
std::shared_ptr<Model> makeCvodesModel(std::shared_ptr<const ContinuousModel> m, double Ts, const CvodesOptions& opt = {});

/// The same map by classic RK4 with `substeps` steps per sample; Jacobians by RK4 on the
/// variational equations (the exact derivative of the RK4 map).
std::shared_ptr<Model> makeRk4Model(std::shared_ptr<const ContinuousModel> m, double Ts, int substeps);

}  // namespace pcmpc::model
