// tube_designer plugin "rpi-directions": a robustly positively invariant tube of
// e+ = (A + B K) e + w, w in W, with facet directions chosen by the user or by default
// (sets/template_rpi.hpp), so that a corridor's row count is bounded by design in any dimension.
#include <chrono>

#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "sets/template_rpi.hpp"
#include "tube/options.hpp"
#include "tube/tube_designer.hpp"

namespace {

class RpiDirectionsDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  struct Options {
    std::optional<Eigen::MatrixXd> directions;
    int powers;
    bool eigen;
    double margin;
    int maxIterations;
    std::optional<pcmpc::plugin::BoxOption> disturbance;
  };
  explicit RpiDirectionsDesigner(const Options& o) : o_(o) {}
  std::string name() const override { return "rpi-directions"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    using pcmpc::sets::Polytope;
    const auto t0 = std::chrono::steady_clock::now();
    const Eigen::Index n = c.A.rows();
    const Eigen::MatrixXd AK = c.A + c.B * c.K;
    pcmpc::tube::Tube t;
    t.disturbance = pcmpc::tube::disturbanceOption(o_.disturbance, n);
    const Polytope W = t.disturbance ? *t.disturbance : c.W;
    Eigen::MatrixXd C;
    if (o_.directions) {
      C = pcmpc::shapedAt(*o_.directions, "/directions", -1, n);
    } else {
      C = pcmpc::sets::defaultTemplate(AK, o_.powers, o_.eigen);
    }
    pcmpc::sets::TemplateRpiOptions to;
    to.margin = o_.margin;
    to.maxIterations = o_.maxIterations;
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
  Options o_;
};

using Options = RpiDirectionsDesigner::Options;
using pcmpc::plugin::atLeast;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .matrix("directions", &Options::directions, "facet normals, one row of n numbers each (default: the template below)")
        .integer("powers", &Options::powers, 2, "default template: +-e_i' (A + B K)^j for j = 0..powers", pcmpc::plugin::between(0, 20))
        .flag("eigen", &Options::eigen, true, "default template: also +- the rows of the inverse real eigenvector basis")
        .number("margin", &Options::margin, 0.001, "relative inflation of the returned set over the last iterate (its invariance margin)",
                pcmpc::plugin::above(0))
        .integer("max_iterations", &Options::maxIterations, 5000, "cap on the fixed-point iteration", atLeast(1))
        .box("disturbance", &Options::disturbance, "box W to reject instead of the level's disturbance (a Parent's model error W^P)");

}  // namespace

PCMPC_TUBE_DESIGNER_PLUGIN(RpiDirectionsDesigner, "rpi-directions", "1.0.0",
                           "robustly positively invariant polytope with fixed facet directions (fixed-point LPs, any dimension)", kOptions)
