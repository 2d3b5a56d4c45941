// A user's model plugin: a torque-driven pendulum, x = [angle, rate], Euler step of length dt.
// theta = 0 hangs down; the linear part (A, B) lets a Parent level predict with it.
#include <cmath>

#include "model/autodiff_model.hpp"
#include "plugin/options.hpp"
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

// The options, declared once: the schema the options are checked against, their defaults,
// `pcmpc plugins` and the typed struct the factory gets all come from this list.
struct Options {
  double dt, gOverL, damping;
};

const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .number("dt", &Options::dt, 0.1, "step [s]", pcmpc::plugin::above(0))
        .number("g_over_l", &Options::gOverL, 1.0, "g / l [1/s^2]", pcmpc::plugin::above(0))
        .number("damping", &Options::damping, 0.1, "viscous damping [1/s]", pcmpc::plugin::atLeast(0));

std::unique_ptr<pcmpc::model::Model> create(const Options& o) { return std::make_unique<Pendulum>(o.dt, o.gOverL, o.damping); }

}  // namespace

PCMPC_MODEL_PLUGIN("pendulum", "0.1.0", "torque-driven pendulum (user plugin template)", kOptions, create)
