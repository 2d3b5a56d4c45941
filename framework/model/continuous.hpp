#pragma once
// Continuous-time models dx/dt = f(x, u) and their zero-order-hold discretisations:
// CVODES with forward sensitivities (exact discrete Jacobians), and fixed-step RK4 for comparison.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <unsupported/Eigen/AutoDiff>

#include "model/autodiff_model.hpp"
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
  Eigen::Index nx() const override { return NX; }
  Eigen::Index nu() const override { return NU; }
  void rhs(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::VectorXd& xdot) const override {
    Eigen::Matrix<double, NX, 1> out;
    self().dynamics(Eigen::Matrix<double, NX, 1>(x), Eigen::Matrix<double, NU, 1>(u), out);
    xdot = out;
  }
  void jacobians(const Eigen::VectorXd& x, const Eigen::VectorXd& u, Eigen::MatrixXd& fx, Eigen::MatrixXd& fu) const override {
    fx.resize(NX, NX);
    fu.resize(NX, NU);
    Eigen::Matrix<double, NX, 1> value;
    autodiffEvaluate<NX, NU>([this](const auto& xa, const auto& ua, auto& out) { self().dynamics(xa, ua, out); }, x, u, value,
                             fx, fu);
  }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

struct CvodesOptions {
  double relTol = 1e-10, absTol = 1e-10;
  long maxSteps = 100000;
  /// Linear multistep family: BDF (stiff systems) or Adams-Moulton (non-stiff; higher orders, fewer
  /// steps on smooth mechanical models). Both use a dense Newton iteration.
  enum class Method { Bdf, Adams } method = Method::Bdf;
  /// Include the sensitivities in the local error test (more accurate derivatives, more steps).
  bool sensitivityErrorControl = true;
};

/// x+ = x(Ts) of dx/dt = f(x, u), u held constant (zero-order hold), by CVODES (BDF, dense
/// Newton). calcDiff adds forward sensitivities for the seeds [I | 0] (dx(Ts)/dx0) and [0 | e_j]
/// (dx(Ts)/du_j). Each ModelData owns its integrator, re-initialised (not re-created) per step.
std::unique_ptr<Model> makeCvodesModel(std::shared_ptr<const ContinuousModel> m, double Ts, const CvodesOptions& opt = {});

/// The same map by classic RK4 with `substeps` steps per sample; Jacobians by RK4 on the
/// variational equations (the exact derivative of the RK4 map).
std::unique_ptr<Model> makeRk4Model(std::shared_ptr<const ContinuousModel> m, double Ts, int substeps);

}  // namespace pcmpc::model
