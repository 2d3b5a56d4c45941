// tube_designer plugin "max-invariant": the largest positively invariant set of e+ = (A + B K) e
// inside |e_i| <= box_i and |K e|_j <= input_j -- a deliberately large Parent tube for a level
// without model error (paper, section Designing the modelling error tube; case study 1).
#include "json/json.hpp"
#include "plugin/plugin_api.hpp"
#include "sets/invariant.hpp"
#include "tube/tube_designer.hpp"

namespace {

class MaxInvariantDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  explicit MaxInvariantDesigner(const nlohmann::json& o) : o_(o) {}
  std::string name() const override { return "max-invariant"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    using pcmpc::sets::Polytope;
    const Eigen::VectorXd box = pcmpc::json::readVector(o_.at("box"), "/box", c.A.rows());
    const Eigen::VectorXd input = pcmpc::json::readVector(o_.at("input"), "/input", c.B.cols());
    const Polytope C = pcmpc::sets::feedbackAdmissible(Polytope::symmetricBox(box), Polytope::symmetricBox(input), c.K);
    pcmpc::sets::InvariantOptions io;
    io.maxIterations = o_.at("max_iterations").get<int>();
    const auto r = pcmpc::sets::maxPositiveInvariant(c.A + c.B * c.K, C, io);
    pcmpc::tube::Tube t;
    t.polytope = r.set;
    t.support = std::make_shared<Polytope>(r.set);
    t.report.set("designer", "max-invariant");
    t.report.set("determinedness", r.determinedness);
    t.report.set("facets", r.set.numConstraints());
    return t;
  }

 private:
  nlohmann::json o_;
};

std::unique_ptr<pcmpc::tube::TubeDesigner> create(const nlohmann::json& o) { return std::make_unique<MaxInvariantDesigner>(o); }

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false, "required": ["box", "input"],
  "properties": {
    "box": {"type": "array", "description": "half widths of the state box the tube must fit in"},
    "input": {"type": "array", "description": "half widths of the input box K E must fit in"},
    "max_iterations": {"type": "integer", "minimum": 1, "default": 500, "description": "cap on the invariant-set iteration"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::TubeDesigner, "max-invariant", "1.0.0",
             "largest positively invariant set of A + B K inside a state box and an input box", kSchema, create)
