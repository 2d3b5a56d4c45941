// model plugin "cart-pole": a continuous-time cart with an inverted pendulum, discretised with
// zero-order hold by CVODES (forward sensitivities) or RK4. State [p, theta, p_dot, theta_dot]
// (theta = 0 upright), input: horizontal force on the cart [N].
#include <cmath>

#include "model/continuous.hpp"
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"

namespace {

class CartPole final : public pcmpc::model::AutoDiffContinuousModel<CartPole, 4, 1> {
 public:
  CartPole(double M, double m, double l, double g) : M_(M), m_(m), l_(l), g_(g) {}
  std::string name() const override { return "cart-pole"; }
  template <class S>
  void dynamics(const Eigen::Matrix<S, 4, 1>& x, const Eigen::Matrix<S, 1, 1>& u, Eigen::Matrix<S, 4, 1>& dx) const {
    using std::cos;
    using std::sin;
    const S s = sin(x(1)), c = cos(x(1));
    const S den = M_ + m_ * s * s;
    dx(0) = x(2);
    dx(1) = x(3);
    dx(2) = (u(0) + m_ * l_ * x(3) * x(3) * s - m_ * g_ * s * c) / den;
    dx(3) = (-u(0) * c - m_ * l_ * x(3) * x(3) * s * c + (M_ + m_) * g_ * s) / (l_ * den);
  }

 private:
  double M_, m_, l_, g_;
};

struct Options {
  double cartMass, poleMass, poleLength, gravity, Ts;
  bool rk4;
  int substeps;
  double relTol, absTol;
  pcmpc::model::CvodesOptions::Method method;
  bool sensitivityErrorControl;
};

using pcmpc::plugin::above;
using Method = pcmpc::model::CvodesOptions::Method;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .number("cart_mass", &Options::cartMass, 1.0, "M [kg]", above(0))
        .number("pole_mass", &Options::poleMass, 0.1, "m [kg]", above(0))
        .number("pole_length", &Options::poleLength, 0.5, "l [m], pivot to centre of mass", above(0))
        .number("gravity", &Options::gravity, 9.81, "g [m/s^2]")
        .number("Ts", &Options::Ts, 0.05, "sampling time [s] (zero-order hold)", above(0))
        .choice<bool>("integrator", &Options::rk4, {{"cvodes", false}, {"rk4", true}}, "cvodes",
                      "CVODES with sensitivities, or fixed-step RK4")
        .integer("substeps", &Options::substeps, 10, "RK4 steps per sample", pcmpc::plugin::atLeast(1))
        .number("rel_tol", &Options::relTol, 1e-10, "CVODES relative tolerance", above(0))
        .number("abs_tol", &Options::absTol, 1e-10, "CVODES absolute tolerance", above(0))
        .choice<Method>("method", &Options::method, {{"bdf", Method::Bdf}, {"adams", Method::Adams}}, "bdf",
                        "CVODES multistep family: BDF (stiff) or Adams (non-stiff)")
        .flag("sensitivity_error_control", &Options::sensitivityErrorControl, true, "CVODES: sensitivities in the local error test");

std::unique_ptr<pcmpc::model::Model> create(const Options& o) {
  auto ct = std::make_shared<CartPole>(o.cartMass, o.poleMass, o.poleLength, o.gravity);
  if (o.rk4) return pcmpc::model::makeRk4Model(ct, o.Ts, o.substeps);
  pcmpc::model::CvodesOptions co;
  co.relTol = o.relTol;
  co.absTol = o.absTol;
  co.method = o.method;
  co.sensitivityErrorControl = o.sensitivityErrorControl;
  return pcmpc::model::makeCvodesModel(ct, o.Ts, co);
}

}  // namespace

PCMPC_MODEL_PLUGIN("cart-pole", "1.0.0", "continuous-time cart-pole (physical parameters), ZOH by CVODES with sensitivities or RK4",
                   kOptions, create)
