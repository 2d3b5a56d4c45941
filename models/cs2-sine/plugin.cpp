// model plugin "cs2-sine": case study 2, x1+ = x2, x2+ = a sin(x1) + b u (Mayne et al. 2011 example).
// Written once as a template; Jacobians come from Eigen's AutoDiff.
#include <cmath>

#include "model/autodiff_model.hpp"
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"

namespace {

class Cs2Sine final : public pcmpc::model::AutoDiffModel<Cs2Sine, 2, 1> {
 public:
  Cs2Sine(double a, double b, double linearPart) : a_(a), b_(b), c_(linearPart) {}
  std::string name() const override { return "cs2-sine"; }

  template <class S>
  void dynamics(const Eigen::Matrix<S, 2, 1>& x, const Eigen::Matrix<S, 1, 1>& u, Eigen::Matrix<S, 2, 1>& xn) const {
    using std::sin;
    xn(0) = x(1);
    xn(1) = a_ * sin(x(0)) + b_ * u(0);
  }

  // x+ = A x + g(x) + B u with A = [0 1; c 0] (c = 0.46 in the paper), g(x) = [0; a sin(x1) - c x1]
  std::optional<pcmpc::model::LinearStructure> structure() const override {
    pcmpc::model::LinearStructure s;
    s.A = (Eigen::MatrixXd(2, 2) << 0, 1, c_, 0).finished();
    s.B = (Eigen::MatrixXd(2, 1) << 0, b_).finished();
    s.linear = false;
    return s;
  }

 private:
  double a_, b_, c_;
};

struct Options {
  double a, b, linearPart;
};

const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .number("a", &Options::a, 1, "gain of sin(x1)")
        .number("b", &Options::b, 1, "input gain")
        .number("linear_part", &Options::linearPart, 0.46, "c in the structure A = [0 1; c 0], g(x) = [0; a sin(x1) - c x1]");

std::unique_ptr<pcmpc::model::Model> create(const Options& o) { return std::make_unique<Cs2Sine>(o.a, o.b, o.linearPart); }

}  // namespace

PCMPC_MODEL_PLUGIN("cs2-sine", "1.0.0", "case study 2: x1+ = x2, x2+ = a sin(x1) + b u (AutoDiff Jacobians)", kOptions, create)
