// tube_designer plugin "mrpi-outer": epsilon-outer approximation of the minimal RPI set of
// e+ = (A + B K) e + w, w in W (Rakovic et al. 2005). W is the level's disturbance set unless
// the options give one (e.g. a Parent's model-error bound W^P).
#include <chrono>

#include "json/json.hpp"
#include "plugin/plugin_api.hpp"
#include "sets/mrpi.hpp"
#include "tube/options.hpp"
#include "tube/tube_designer.hpp"

namespace {

class MrpiOuterDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  explicit MrpiOuterDesigner(const nlohmann::json& o) : o_(o) {}
  std::string name() const override { return "mrpi-outer"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    using pcmpc::sets::Polytope;
    const auto given = pcmpc::tube::disturbanceOption(o_, c.A.rows());
    const Polytope W = given ? *given : c.W;
    pcmpc::sets::MrpiOptions mo;
    mo.epsilon = o_.at("epsilon").get<double>();
    mo.maxTerms = o_.at("max_terms").get<int>();
    mo.maxFacets = o_.at("max_facets").get<long>();
    const auto t0 = std::chrono::steady_clock::now();
    auto F = std::make_shared<pcmpc::sets::MrpiOuter>(c.A + c.B * c.K, W, mo);
    pcmpc::tube::Tube t;
    t.disturbance = given;
    t.polytope = F->polytope().removeRedundant();
    t.support = F;
    t.report.set("designer", "mrpi-outer");
    t.report.set("s", F->terms());
    t.report.set("alpha", F->alpha());
    t.report.set("epsilon", F->epsilon());
    t.report.set("inflation", F->inflation());
    t.report.set("facets", t.polytope.numConstraints());
    t.report.set("seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return t;
  }

 private:
  nlohmann::json o_;
};

std::unique_ptr<pcmpc::tube::TubeDesigner> create(const nlohmann::json& o) { return std::make_unique<MrpiOuterDesigner>(o); }

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "epsilon": {"type": "number", "exclusiveMinimum": 0, "default": 1e-3,
                "description": "accuracy of the outer approximation (infinity norm)"},
    "max_terms": {"type": "integer", "minimum": 1, "default": 5000, "description": "cap on the number of Minkowski terms s"},
    "max_facets": {"type": "integer", "minimum": 4, "default": 20000,
                   "description": "cap on the explicit tube's facets (dimension >= 3: 2 C(s n, n - 1) before pruning); above it the design fails with a message"},
    "disturbance": {"type": "object", "additionalProperties": false, "required": ["lower", "upper"],
                    "properties": {"lower": {"type": "array"}, "upper": {"type": "array"}},
                    "description": "box W to reject instead of the system's disturbance (a Parent's model error W^P)"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::TubeDesigner, "mrpi-outer", "1.0.0",
             "epsilon-outer approximation of the minimal robust positively invariant set (Rakovic et al. 2005)", kSchema,
             create)
