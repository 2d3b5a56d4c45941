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
  std::shared_ptr<pcmpc::model::Model> m;
  if (o.at("integrator").get<std::string>() == "rk4") {
    m = pcmpc::model::makeRk4Model(ct, Ts, o.at("substeps").get<int>());
  } else {
    pcmpc::model::CvodesOptions co;
    co.relTol = o.at("rel_tol").get<double>();
    co.absTol = o.at("abs_tol").get<double>();
    m = pcmpc::model::makeCvodesModel(ct, Ts, co);
  }
  // the registry owns a unique_ptr<Model>: wrap the shared one
  struct Holder final : pcmpc::model::Model {
    explicit Holder(std::shared_ptr<pcmpc::model::Model> p) : p_(std::move(p)) {}
    Eigen::Index nx() const override { return p_->nx(); }
    Eigen::Index nu() const override { return p_->nu(); }
    std::string name() const override { return p_->name(); }
    std::unique_ptr<pcmpc::model::ModelData> createData() const override { return p_->createData(); }
    void calc(pcmpc::model::ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override { p_->calc(d, x, u); }
    void calcDiff(pcmpc::model::ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override { p_->calcDiff(d, x, u); }
    pcmpc::model::JacobianKind jacobianKind() const override { return p_->jacobianKind(); }
    std::optional<pcmpc::model::LinearStructure> structure() const override { return p_->structure(); }
    double samplingTime() const override { return p_->samplingTime(); }
    std::shared_ptr<pcmpc::model::Model> p_;
  };
  return std::make_unique<Holder>(m);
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
    "abs_tol": {"type": "number", "exclusiveMinimum": 0, "default": 1e-10, "description": "CVODES absolute tolerance"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "cart-pole", "1.0.0",
             "continuous-time cart-pole (physical parameters), ZOH by CVODES with sensitivities or RK4", kSchema, create)
