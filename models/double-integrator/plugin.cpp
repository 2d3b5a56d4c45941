// model plugin "double-integrator": case study 1, x1+ = x1 + Ts x2 + Ts^2/2 u * c, x2+ = x2 + Ts u.
// With the defaults (Ts = 1, exact = false) it is the paper's A = [1 1; 0 1], B = [0; 1].
#include "model/model.hpp"
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"

namespace {
struct Options {
  double Ts;
  bool exact;
};

const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .number("Ts", &Options::Ts, 1, "sampling time [s]", pcmpc::plugin::above(0))
        .flag("exact", &Options::exact, false, "true: exact ZOH (B = [Ts^2/2; Ts]); false: the paper's B = [0; Ts]");

std::unique_ptr<pcmpc::model::Model> create(const Options& o) {
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 1, o.Ts, 0, 1;
  // exact zero-order-hold discretisation of the continuous double integrator, or the paper's Euler form
  B << (o.exact ? 0.5 * o.Ts * o.Ts : 0.0), o.Ts;
  return std::make_unique<pcmpc::model::LinearModel>(A, B, "double-integrator", o.Ts);
}
}  // namespace

PCMPC_MODEL_PLUGIN("double-integrator", "1.0.0", "position/velocity double integrator of case study 1 (A = [1 Ts; 0 1])", kOptions,
                   create)
