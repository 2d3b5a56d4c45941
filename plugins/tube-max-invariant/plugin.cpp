// tube_designer plugin "max-invariant": the largest positively invariant set of e+ = (A + B K) e
// inside |e_i| <= box_i and |K e|_j <= input_j -- a deliberately large Parent tube for a level
// without model error (paper, section Designing the modelling error tube; case study 1).
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "sets/invariant.hpp"
#include "tube/tube_designer.hpp"

namespace {

class MaxInvariantDesigner final : public pcmpc::tube::TubeDesigner {
 public:
  struct Options {
    std::optional<Eigen::VectorXd> box, input;
    int maxIterations;
  };
  explicit MaxInvariantDesigner(const Options& o) : o_(o) {}
  std::string name() const override { return "max-invariant"; }
  pcmpc::tube::Tube design(const pcmpc::tube::TubeContext& c) const override {
    using pcmpc::sets::Polytope;
    const Eigen::VectorXd box = pcmpc::sizedAt(*o_.box, "/box", c.A.rows());
    const Eigen::VectorXd input = pcmpc::sizedAt(*o_.input, "/input", c.B.cols());
    const Polytope C = pcmpc::sets::feedbackAdmissible(Polytope::symmetricBox(box), Polytope::symmetricBox(input), c.K);
    pcmpc::sets::InvariantOptions io;
    io.maxIterations = o_.maxIterations;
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
  Options o_;
};

using Options = MaxInvariantDesigner::Options;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .vector("box", &Options::box, "half widths of the state box the tube must fit in", true)
        .vector("input", &Options::input, "half widths of the input box K E must fit in", true)
        .integer("max_iterations", &Options::maxIterations, 500, "cap on the invariant-set iteration", pcmpc::plugin::atLeast(1));

}  // namespace

PCMPC_TUBE_DESIGNER_PLUGIN(MaxInvariantDesigner, "max-invariant", "1.0.0",
                           "largest positively invariant set of A + B K inside a state box and an input box", kOptions)
