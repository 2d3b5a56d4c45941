// A user's model plugin: a torque-driven pendulum, x = [angle, rate], Euler step of length dt.
// theta = 0 hangs down; the linear part (A, B) lets a Parent level predict with it.
#include <cmath>

#include "model/autodiff_model.hpp"
#include "plugin/plugin_api.hpp"

namespace {

class Pendulum final : public pcmpc::model::AutoDiffModel<Pendulum, 2, 1> {
 public:
  Pendulum(double dt, double g_over_l, double damping) : dt_(dt), w2_(g_over_l), c_(damping) {}
  std::string name() const override { return "pendulum"; }
  template <class S>
  void dynamics(const Eigen::Matrix<S, 2, 1>& x, const Eigen::Matrix<S, 1, 1>& u, Eigen::Matrix<S, 2, 1>& xn) const {
    using std::sin;
    xn(0) = x(0) + dt_ * x(1);
    xn(1) = x(1) + dt_ * (-w2_ * sin(x(0)) - c_ * x(1) + u(0));
  }
  std::optional<pcmpc::model::LinearStructure> structure() const override {
    pcmpc::model::LinearStructure s;
    s.A = (Eigen::MatrixXd(2, 2) << 1, dt_, -w2_ * dt_, 1 - c_ * dt_).finished();
    s.B = (Eigen::MatrixXd(2, 1) << 0, dt_).finished();
    s.linear = false;
    return s;
  }

 private:
  double dt_, w2_, c_;
};

std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json& o) {
  return std::make_unique<Pendulum>(o.at("dt").get<double>(), o.at("g_over_l").get<double>(), o.at("damping").get<double>());
}

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "dt": {"type": "number", "exclusiveMinimum": 0, "default": 0.1, "description": "step [s]"},
    "g_over_l": {"type": "number", "exclusiveMinimum": 0, "default": 1.0, "description": "g / l [1/s^2]"},
    "damping": {"type": "number", "minimum": 0, "default": 0.1, "description": "viscous damping [1/s]"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "pendulum", "0.1.0", "torque-driven pendulum (user plugin template)", kSchema, create)
