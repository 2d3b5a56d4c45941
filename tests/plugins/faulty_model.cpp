// Test plugin "faulty": case study 2's dynamics x1+ = x2, x2+ = sin(x1) + u with a fault switched
// on by options: it throws, returns NaN, or returns a vector of the wrong size, in calc, in
// calcDiff or in both, from the (after_calls + 1)-th call of those on. Used by test_faults only.
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "model/model.hpp"
#include "plugin/plugin_api.hpp"

namespace {

class Faulty final : public pcmpc::model::Model {
 public:
  Faulty(std::string fault, std::string where, long after) : fault_(std::move(fault)), where_(std::move(where)), after_(after) {}
  Eigen::Index nx() const override { return 2; }
  Eigen::Index nu() const override { return 1; }
  std::string name() const override { return "faulty"; }
  pcmpc::model::JacobianKind jacobianKind() const override { return pcmpc::model::JacobianKind::Analytic; }
  std::optional<pcmpc::model::LinearStructure> structure() const override {
    pcmpc::model::LinearStructure s;
    s.A = (Eigen::MatrixXd(2, 2) << 0, 1, 0.46, 0).finished();
    s.B = (Eigen::MatrixXd(2, 1) << 0, 1).finished();
    return s;
  }
  void calc(pcmpc::model::ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override {
    d.xnext << x(1), std::sin(x(0)) + u(0);
    if (where_ != "calcDiff") inject(d);
  }
  void calcDiff(pcmpc::model::ModelData& d, const Eigen::VectorXd& x, const Eigen::VectorXd& u) const override {
    d.xnext << x(1), std::sin(x(0)) + u(0);
    d.Fx << 0, 1, std::cos(x(0)), 0;
    d.Fu << 0, 1;
    if (where_ != "calc") inject(d);
  }

 private:
  void inject(pcmpc::model::ModelData& d) const {
    if (calls_++ < after_) return;
    if (fault_ == "throw") throw std::runtime_error("simulated failure inside the plugin");
    if (fault_ == "nan") d.xnext(1) = std::numeric_limits<double>::quiet_NaN();
    if (fault_ == "wrong-size") d.xnext = Eigen::VectorXd::Zero(3);
  }
  std::string fault_, where_;
  long after_;
  mutable std::atomic<long> calls_{0};
};

std::unique_ptr<pcmpc::model::Model> create(const nlohmann::json& o) {
  return std::make_unique<Faulty>(o.at("fault").get<std::string>(), o.at("in").get<std::string>(),
                                  o.at("after_calls").get<long>());
}

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "fault": {"enum": ["none", "throw", "nan", "wrong-size"], "default": "none"},
    "in": {"enum": ["calc", "calcDiff", "both"], "default": "both"},
    "after_calls": {"type": "integer", "minimum": 0, "default": 0, "description": "calls that still succeed"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::Model, "faulty", "1.0.0", "test model with injectable faults", kSchema, create)
