// qp_solver plugin "dense-active-set": Goldfarb-Idnani dual active-set method.
#include "goldfarb_idnani.hpp"
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"

namespace {
using Options = pcmpc::plugins::GoldfarbIdnaniOptions;
using pcmpc::plugin::above;
using pcmpc::plugin::atLeast;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .integer("max_iterations", &Options::maxIterations, 2000, "cap on add/drop steps", atLeast(1))
        .number("tolerance", &Options::tolerance, 1e-11,
                "primal feasibility tolerance, relative to 1 + |b_i| + |x|_inf (below the tube checks: 1e-7 + 1e-8 |z|_inf)", above(0))
        .number("time_limit", &Options::timeLimit, 0, "seconds per solve, 0 for none", atLeast(0))
        .number("kkt_tolerance", &Options::kktTolerance, 1e-6,
                "a returned point whose KKT residual exceeds this is reported as a numerical failure", above(0));
}  // namespace

PCMPC_QP_SOLVER_PLUGIN(pcmpc::plugins::GoldfarbIdnani, "dense-active-set", "1.0.0",
                       "dense strictly convex QPs by the Goldfarb-Idnani dual active-set method (warm start from an active set)",
                       kOptions)
