// tube_designer plugin "box": a given box |e_i| <= half_widths_i (a design choice checked
// empirically, e.g. case study 2's Child tube, for which no fixed tube is robustly invariant).
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "tube/tube_designer.hpp"

namespace {

class BoxDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  struct Options {
    std::optional<Eigen::VectorXd> halfWidths;
  };
  explicit BoxDesigner(const Options& o) : o_(o) {}
  std::string name() const override { return "box"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    const Eigen::VectorXd hw = pcmpc::sizedAt(*o_.halfWidths, "/half_widths", c.A.rows());
    pcmpc::tube::Tube t;
    t.polytope = pcmpc::sets::Polytope::symmetricBox(hw);
    t.support = std::make_shared<pcmpc::sets::Polytope>(t.polytope);
    // Report whether the box is robustly invariant: sigma_{A_K E (+) W}(H_i) <= h_i for every facet.
    const Eigen::MatrixXd AK = c.A + c.B * c.K;
    bool invariant = true;
    for (Eigen::Index i = 0; i < t.polytope.numConstraints(); ++i) {
      const Eigen::VectorXd hi = t.polytope.H().row(i).transpose();
      invariant = invariant && t.polytope.support(AK.transpose() * hi) + c.W.support(hi) <= t.polytope.h()(i) + 1e-9;
    }
    t.report.set("designer", "box");
    t.report.set("facets", t.polytope.numConstraints());
    t.report.set("robustly_invariant", invariant);
    return t;
  }

 private:
  Options o_;
};

const pcmpc::plugin::OptionList<BoxDesigner::Options> kOptions = pcmpc::plugin::OptionList<BoxDesigner::Options>().vector(
    "half_widths", &BoxDesigner::Options::halfWidths, "|e_i| <= half_widths_i", true);

}  // namespace

PCMPC_TUBE_DESIGNER_PLUGIN(BoxDesigner, "box", "1.0.0", "a given box tube (reports whether it is robustly invariant)", kOptions)
