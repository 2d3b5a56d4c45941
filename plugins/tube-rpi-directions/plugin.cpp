// tube_designer plugin "rpi-directions": a robustly positively invariant tube of
// e+ = (A + B K) e + w, w in W, with facet directions chosen by the user or by default
// (sets/template_rpi.hpp), so that a corridor's row count is bounded by design in any dimension.
#include <chrono>

#include "json/json.hpp"
#include "plugin/plugin_api.hpp"
#include "sets/template_rpi.hpp"
#include "tube/options.hpp"
#include "tube/tube_designer.hpp"

namespace {

class RpiDirectionsDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  explicit RpiDirectionsDesigner(const nlohmann::json& o) : o_(o) {}
  std::string name() const override { return "rpi-directions"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    using pcmpc::sets::Polytope;
    const auto t0 = std::chrono::steady_clock::now();
    const Eigen::Index n = c.A.rows();
    const Eigen::MatrixXd AK = c.A + c.B * c.K;
    pcmpc::tube::Tube t;
    t.disturbance = pcmpc::tube::disturbanceOption(o_, n);
    const Polytope W = t.disturbance ? *t.disturbance : c.W;
    Eigen::MatrixXd C;
    if (o_.contains("directions")) {
      const auto& d = o_["directions"];
      if (!d.is_array() || d.empty()) throw pcmpc::ConfigError("/directions", "must be a non-empty array of rows");
      C = pcmpc::json::readMatrix(d, "/directions", static_cast<Eigen::Index>(d.size()), n);
    } else {
      C = pcmpc::sets::defaultTemplate(AK, o_.at("powers").get<int>(), o_.at("eigen").get<bool>());
    }
    pcmpc::sets::TemplateRpiOptions to;
    to.margin = o_.at("margin").get<double>();
    to.maxIterations = o_.at("max_iterations").get<int>();
    const auto r = pcmpc::sets::templateRpi(AK, W, C, to);
    t.polytope = r.set.removeRedundant();
    t.support = std::make_shared<Polytope>(t.polytope);
    t.report.set("designer", "rpi-directions");
    t.report.set("directions", C.rows());
    t.report.set("iterations", r.iterations);
    t.report.set("margin", to.margin);
    t.report.set("facets", t.polytope.numConstraints());
    t.report.set("seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return t;
  }

 private:
  nlohmann::json o_;
};

std::unique_ptr<pcmpc::tube::TubeDesigner> create(const nlohmann::json& o) { return std::make_unique<RpiDirectionsDesigner>(o); }

constexpr const char* kSchema = R"JSON({
  "type": "object", "additionalProperties": false,
  "properties": {
    "directions": {"type": "array", "description": "facet normals, one row of n numbers each (default: the template below)"},
    "powers": {"type": "integer", "minimum": 0, "maximum": 20, "default": 2,
               "description": "default template: +-e_i' (A + B K)^j for j = 0..powers"},
    "eigen": {"type": "boolean", "default": true, "description": "default template: also +- the rows of the inverse real eigenvector basis"},
    "margin": {"type": "number", "exclusiveMinimum": 0, "default": 0.001,
               "description": "relative inflation of the returned set over the last iterate (its invariance margin)"},
    "max_iterations": {"type": "integer", "minimum": 1, "default": 5000, "description": "cap on the fixed-point iteration"},
    "disturbance": {"type": "object", "additionalProperties": false, "required": ["lower", "upper"],
                    "properties": {"lower": {"type": "array"}, "upper": {"type": "array"}},
                    "description": "box W to reject instead of the level's disturbance (a Parent's model error W^P)"}
  }
})JSON";

}  // namespace

PCMPC_PLUGIN(pcmpc::plugin::Family::TubeDesigner, "rpi-directions", "1.0.0",
             "robustly positively invariant polytope with fixed facet directions (fixed-point LPs, any dimension)", kSchema,
             create)
