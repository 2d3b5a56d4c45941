// model plugin "linear": x+ = A x + B u with A, B from JSON.
// Errors name pointers relative to the options ("/A"); the registry puts the options' own pointer
// in front ("/system/model/options/A").
#include "model/model.hpp"
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "util/shape.hpp"

namespace {
struct Options {
  std::optional<Eigen::MatrixXd> A, B;
  double Ts;
};

const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .matrix("A", &Options::A, "n x n state matrix (array of rows)", true)
        .matrix("B", &Options::B, "n x m input matrix (array of rows)", true)
        .number("Ts", &Options::Ts, 1, "sampling time [s]", pcmpc::plugin::above(0));

std::unique_ptr<pcmpc::model::Model> create(const Options& o) {
  using pcmpc::ConfigError;
  using pcmpc::shapeString;
  const Eigen::MatrixXd& A = *o.A;
  if (A.rows() != A.cols())
    throw ConfigError("/A", "A must be square (n x n, one row and column per state): expected a " +
                                shapeString(A.rows(), A.rows()) + " matrix, got " + shapeString(A.rows(), A.cols()));
  const Eigen::MatrixXd B = pcmpc::shapedAt(*o.B, "/B", A.rows(), -1);  // one row per state, one column per input
  if (B.cols() == 0) throw ConfigError("/B", "expected at least one column (one per input), got " + shapeString(B.rows(), B.cols()));
  return std::make_unique<pcmpc::model::LinearModel>(A, B, "linear", o.Ts);
}
}  // namespace

PCMPC_MODEL_PLUGIN("linear", "1.0.0", "linear discrete-time model x+ = A x + B u", kOptions, create)
