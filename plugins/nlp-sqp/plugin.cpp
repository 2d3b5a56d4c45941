// nlp_solver plugin "sqp": SQP on the dense active-set QP solver (fast for small Child problems).
#include "plugin/plugin_api.hpp"
#include "sqp.hpp"

namespace {
class SqpNlp final : public pcmpc::solver::NlpSolver {
 public:
  explicit SqpNlp(const nlohmann::json& o)
      : sqp_({o.at("max_iterations").get<int>(), o.at("tolerance").get<double>(), o.at("time_limit").get<double>(),
              o.at("hessian").get<std::string>() == "exact", o.at("regularization").get<double>()}) {}
  std::string name() const override { return "sqp"; }
  pcmpc::solver::NlpResult solve(const pcmpc::solver::NlpProblem& p, const pcmpc::solver::NlpWarmStart& w) override {
    return sqp_.solve(p, w);
  }
  void solveInto(const pcmpc::solver::NlpProblem& p, const pcmpc::solver::NlpWarmStart& w, pcmpc::solver::NlpResult& out) override {
    sqp_.solve(p, w, out);
  }
  bool setTimeLimit(double seconds) override {
    sqp_.setTimeLimit(seconds);
    return true;
  }

 private:
  pcmpc::plugins::Sqp sqp_;
};
std::unique_ptr<pcmpc::solver::NlpSolver> create(const nlohmann::json& o) { return std::make_unique<SqpNlp>(o); }

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "max_iterations": {"type": "integer", "minimum": 1, "default": 50,
                       "description": "SQP iterations; 1 = real-time iteration (one QP, full step)"},
    "tolerance": {"type": "number", "exclusiveMinimum": 0, "default": 1e-8, "description": "step and feasibility tolerance"},
    "time_limit": {"type": "number", "minimum": 0, "default": 0, "description": "seconds per solve, 0 for none"},
    "hessian": {"enum": ["gauss-newton", "exact"], "default": "gauss-newton",
                "description": "the cost's Hessian (Gauss-Newton), or the Lagrangian's with regularisation"},
    "regularization": {"type": "number", "minimum": 0, "default": 1e-8, "description": "added to the Hessian's diagonal"}
  }
})JSON";
}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::NlpSolver, "sqp", "1.0.0",
             "SQP with Goldfarb-Idnani QP subproblems, l1-merit line search, RTI mode (max_iterations = 1)", kSchema, create)
