// model plugin "linear": x+ = A x + B u with A, B from JSON.
// Errors name pointers relative to the options ("/A"); the registry puts the options' own pointer
// in front ("/system/model/options/A").
#include "json/json.hpp"
#include "util/shape.hpp"
#include "model/model.hpp"
#include "plugin/plugin_api.hpp"

namespace {
std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json& o) {
  using pcmpc::shapeString;
  using pcmpc::ConfigError;
  using pcmpc::json::readMatrix;
  const Eigen::MatrixXd A = readMatrix(o.at("A"), "/A");
  if (A.rows() != A.cols())
    throw ConfigError("/A", "A must be square (n x n, one row and column per state): expected a " +
                                shapeString(A.rows(), A.rows()) + " matrix, got " + shapeString(A.rows(), A.cols()));
  const Eigen::MatrixXd B = readMatrix(o.at("B"), "/B", A.rows(), -1);  // one row per state, one column per input
  if (B.cols() == 0) throw ConfigError("/B", "expected at least one column (one per input), got " + shapeString(B.rows(), B.cols()));
  return std::make_unique<pcmpc::model::LinearModel>(A, B, "linear", o.at("Ts").get<double>());
}

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false, "required": ["A", "B"],
  "properties": {
    "A": {"type": "array", "description": "n x n state matrix (array of rows)"},
    "B": {"type": "array", "description": "n x m input matrix (array of rows)"},
    "Ts": {"type": "number", "exclusiveMinimum": 0, "default": 1, "description": "sampling time [s]"}
  }
})JSON";
}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "linear", "1.0.0", "linear discrete-time model x+ = A x + B u", kSchema, create)
