// tube_designer plugin "mrpi-outer": epsilon-outer approximation of the minimal RPI set of
// e+ = (A + B K) e + w, w in W (Rakovic et al. 2005). W is the level's disturbance set unless
// the options give one (e.g. a Parent's model-error bound W^P).
#include <chrono>

#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "sets/mrpi.hpp"
#include "tube/options.hpp"
#include "tube/tube_designer.hpp"

namespace {

class MrpiOuterDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  struct Options {
    double epsilon;
    int maxTerms;
    long maxFacets;
    std::optional<pcmpc::plugin::BoxOption> disturbance;
  };
  explicit MrpiOuterDesigner(const Options& o) : o_(o) {}
  std::string name() const override { return "mrpi-outer"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    using pcmpc::sets::Polytope;
    const auto given = pcmpc::tube::disturbanceOption(o_.disturbance, c.A.rows());
    const Polytope W = given ? *given : c.W;
    pcmpc::sets::MrpiOptions mo;
    mo.epsilon = o_.epsilon;
    mo.maxTerms = o_.maxTerms;
    mo.maxFacets = o_.maxFacets;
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
  Options o_;
};

using Options = MrpiOuterDesigner::Options;
using pcmpc::plugin::atLeast;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .number("epsilon", &Options::epsilon, 1e-3, "accuracy of the outer approximation (infinity norm)", pcmpc::plugin::above(0))
        .integer("max_terms", &Options::maxTerms, 5000, "cap on the number of Minkowski terms s", atLeast(1))
        .integer("max_facets", &Options::maxFacets, 20000L,
                 "cap on the explicit tube's facets (dimension >= 3: 2 C(s n, n - 1) before pruning); above it the design fails with a "
                 "message",
                 atLeast(4))
        .box("disturbance", &Options::disturbance, "box W to reject instead of the system's disturbance (a Parent's model error W^P)");

}  // namespace

PCMPC_TUBE_DESIGNER_PLUGIN(MrpiOuterDesigner, "mrpi-outer", "1.0.0",
                           "epsilon-outer approximation of the minimal robust positively invariant set (Rakovic et al. 2005)", kOptions)
