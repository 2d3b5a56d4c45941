// nlp_solver plugin "ipopt": interior point (Ipopt 3.11, MUMPS), exact or L-BFGS Hessian.
#include "ipopt_adapter.hpp"
#include "plugin/plugin_api.hpp"

namespace {
class IpoptNlp final : public pcmpc::solver::NlpSolver {
 public:
  explicit IpoptNlp(const nlohmann::json& o) : runner_(pcmpc::plugins::IpoptOptions::fromJson(o)) {}
  std::string name() const override { return "ipopt"; }
  pcmpc::solver::NlpResult solve(const pcmpc::solver::NlpProblem& p, const pcmpc::solver::NlpWarmStart& w) override {
    return runner_.solve(p, w);
  }
  bool setTimeLimit(double seconds) override {
    runner_.setTimeLimit(seconds);
    return true;
  }

 private:
  pcmpc::plugins::IpoptRunner runner_;
};
std::unique_ptr<pcmpc::solver::NlpSolver> create(const nlohmann::json& o) { return std::make_unique<IpoptNlp>(o); }
}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::NlpSolver, "ipopt", "1.0.0",
             "Ipopt interior-point NLP solver (exact or limited-memory Hessian, primal-dual warm start)",
             pcmpc::plugins::ipoptOptionsSchema(), create)
