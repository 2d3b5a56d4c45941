// model plugin "cart-pole": a continuous-time cart with an inverted pendulum, discretised with
// zero-order hold by CVODES (forward sensitivities) or RK4. State [p, theta, p_dot, theta_dot]
// (theta = 0 upright), input: horizontal force on the cart [N].
#include <cmath>

#include "model/continuous.hpp"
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

std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json& o) {
  auto ct = std::make_shared<CartPole>(o.at("cart_mass").get<double>(), o.at("pole_mass").get<double>(),
                                       o.at("pole_length").get<double>(), o.at("gravity").get<double>());
  const double Ts = o.at("Ts").get<double>();
  if (o.at("integrator").get<std::string>() == "rk4") return pcmpc::model::makeRk4Model(ct, Ts, o.at("substeps").get<int>());
  pcmpc::model::CvodesOptions co;
  co.relTol = o.at("rel_tol").get<double>();
  co.absTol = o.at("abs_tol").get<double>();
  co.method = o.at("method").get<std::string>() == "adams" ? pcmpc::model::CvodesOptions::Method::Adams
                                                             : pcmpc::model::CvodesOptions::Method::Bdf;
  co.sensitivityErrorControl = o.at("sensitivity_error_control").get<bool>();
  return pcmpc::model::makeCvodesModel(ct, Ts, co);
}

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "cart_mass": {"type": "number", "exclusiveMinimum": 0, "default": 1.0, "description": "M [kg]"},
    "pole_mass": {"type": "number", "exclusiveMinimum": 0, "default": 0.1, "description": "m [kg]"},
    "pole_length": {"type": "number", "exclusiveMinimum": 0, "default": 0.5, "description": "l [m], pivot to centre of mass"},
    "gravity": {"type": "number", "default": 9.81, "description": "g [m/s^2]"},
    "Ts": {"type": "number", "exclusiveMinimum": 0, "default": 0.05, "description": "sampling time [s] (zero-order hold)"},
    "integrator": {"enum": ["cvodes", "rk4"], "default": "cvodes", "description": "CVODES with sensitivities, or fixed-step RK4"},
    "substeps": {"type": "integer", "minimum": 1, "default": 10, "description": "RK4 steps per sample"},
    "rel_tol": {"type": "number", "exclusiveMinimum": 0, "default": 1e-10, "description": "CVODES relative tolerance"},
    "abs_tol": {"type": "number", "exclusiveMinimum": 0, "default": 1e-10, "description": "CVODES absolute tolerance"},
    "method": {"enum": ["bdf", "adams"], "default": "bdf", "description": "CVODES multistep family: BDF (stiff) or Adams (non-stiff)"},
    "sensitivity_error_control": {"type": "boolean", "default": true, "description": "CVODES: sensitivities in the local error test"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "cart-pole", "1.0.0",
             "continuous-time cart-pole (physical parameters), ZOH by CVODES with sensitivities or RK4", kSchema, create)
