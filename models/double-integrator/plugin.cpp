// model plugin "double-integrator": case study 1, x1+ = x1 + Ts x2 + Ts^2/2 u * c, x2+ = x2 + Ts u.
// With the defaults (Ts = 1, exact = false) it is the paper's A = [1 1; 0 1], B = [0; 1].
#include "model/model.hpp"
#include "plugin/plugin_api.hpp"

namespace {
std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json& o) {
  const double Ts = o.at("Ts").get<double>();
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 1, Ts, 0, 1;
  // exact zero-order-hold discretisation of the continuous double integrator, or the paper's Euler form
  B << (o.at("exact").get<bool>() ? 0.5 * Ts * Ts : 0.0), Ts;
  return std::make_unique<pcmpc::model::LinearModel>(A, B, "double-integrator", Ts);
}
constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "Ts": {"type": "number", "exclusiveMinimum": 0, "default": 1, "description": "sampling time [s]"},
    "exact": {"type": "boolean", "default": false,
              "description": "true: exact ZOH (B = [Ts^2/2; Ts]); false: the paper's B = [0; Ts]"}
  }
})JSON";
}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "double-integrator", "1.0.0",
             "position/velocity double integrator of case study 1 (A = [1 Ts; 0 1])", kSchema, create)
