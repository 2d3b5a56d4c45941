// Test plugin "faulty": case study 2's dynamics x1+ = x2, x2+ = sin(x1) + u with a fault switched
// on by options: it throws, returns NaN, or returns a vector of the wrong size, in calc, in
// calcDiff or in both, from the (after_calls + 1)-th call of those on. Used by test_faults only.
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "model/model.hpp"
#include "plugin/options.hpp"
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

struct Options {
  std::string fault, in;
  long afterCalls;
};

const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .choice<std::string>("fault", &Options::fault, {{"none", "none"}, {"throw", "throw"}, {"nan", "nan"}, {"wrong-size", "wrong-size"}},
                             "none", "the fault to inject")
        .choice<std::string>("in", &Options::in, {{"calc", "calc"}, {"calcDiff", "calcDiff"}, {"both", "both"}}, "both",
                             "where the fault is injected")
        .integer("after_calls", &Options::afterCalls, 0L, "calls that still succeed", pcmpc::plugin::atLeast(0));

std::unique_ptr<pcmpc::model::Model> create(const Options& o) { return std::make_unique<Faulty>(o.fault, o.in, o.afterCalls); }

}  // namespace

PCMPC_MODEL_PLUGIN("faulty", "1.0.0", "test model with injectable faults", kOptions, create)
