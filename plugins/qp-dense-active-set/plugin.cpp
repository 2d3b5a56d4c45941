// qp_solver plugin "dense-active-set": Goldfarb-Idnani dual active-set method.
#include "goldfarb_idnani.hpp"
#include "plugin/plugin_api.hpp"

namespace {

class DenseActiveSet final : public pcmpc::solver::QpSolver {
 public:
  explicit DenseActiveSet(const nlohmann::json& o)
      : gi_({o.at("max_iterations").get<int>(), o.at("tolerance").get<double>(), o.at("time_limit").get<double>(),
             o.at("kkt_tolerance").get<double>()}) {}
  std::string name() const override { return "dense-active-set"; }
  pcmpc::solver::QpSolution solve(const pcmpc::solver::QpProblem& p, const pcmpc::solver::QpWarmStart* warm) override {
    return gi_.solve(p, warm);
  }
  void solveInto(const pcmpc::solver::QpProblem& p, const pcmpc::solver::QpWarmStart* warm, pcmpc::solver::QpSolution& out) override {
    gi_.solve(p, warm, out);
  }
  bool setTimeLimit(double seconds) override {
    gi_.setTimeLimit(seconds);
    return true;
  }

 private:
  pcmpc::plugins::GoldfarbIdnani gi_;
};

std::unique_ptr<pcmpc::solver::QpSolver> create(const nlohmann::json& o) { return std::make_unique<DenseActiveSet>(o); }

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "max_iterations": {"type": "integer", "minimum": 1, "default": 2000,
                       "description": "cap on add/drop steps"},
    "tolerance": {"type": "number", "exclusiveMinimum": 0, "default": 1e-11,
                  "description": "primal feasibility tolerance, relative to 1 + |b_i| + |x|_inf (below the tube checks: 1e-7 + 1e-8 |z|_inf)"},
    "time_limit": {"type": "number", "minimum": 0, "default": 0,
                   "description": "seconds per solve, 0 for none"},
    "kkt_tolerance": {"type": "number", "exclusiveMinimum": 0, "default": 1e-6,
                      "description": "a returned point whose KKT residual exceeds this is reported as a numerical failure"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::QpSolver, "dense-active-set", "1.0.0",
             "dense strictly convex QPs by the Goldfarb-Idnani dual active-set method (warm start from an active set)",
             kSchema, create)
