// nlp_solver plugin "sqp": SQP on the dense active-set QP solver (fast for small Child problems).
#include "plugin/options.hpp"
#include "plugin/plugin_api.hpp"
#include "sqp.hpp"

namespace {
using Options = pcmpc::plugins::SqpOptions;
using pcmpc::plugin::above;
using pcmpc::plugin::atLeast;
const pcmpc::plugin::OptionList<Options> kOptions =
    pcmpc::plugin::OptionList<Options>()
        .integer("max_iterations", &Options::maxIterations, 50, "SQP iterations; 1 = real-time iteration (one QP, full step)", atLeast(1))
        .number("tolerance", &Options::tolerance, 1e-8, "step and feasibility tolerance", above(0))
        .number("time_limit", &Options::timeLimit, 0, "seconds per solve, 0 for none", atLeast(0))
        .choice<bool>("hessian", &Options::exactHessian, {{"gauss-newton", false}, {"exact", true}}, "gauss-newton",
                      "the cost's Hessian (Gauss-Newton), or the Lagrangian's with regularisation")
        .number("regularization", &Options::regularization, 1e-8, "added to the Hessian's diagonal", atLeast(0));
}  // namespace

PCMPC_NLP_SOLVER_PLUGIN(pcmpc::plugins::Sqp, "sqp", "1.0.0",
                        "SQP with Goldfarb-Idnani QP subproblems, l1-merit line search, RTI mode (max_iterations = 1)", kOptions)
