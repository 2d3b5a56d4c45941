// nlp_solver plugin "ipopt": interior point (Ipopt 3.11, MUMPS), exact or L-BFGS Hessian.
#include "ipopt_adapter.hpp"
#include "plugin/plugin_api.hpp"

PCMPC_NLP_SOLVER_PLUGIN(pcmpc::plugins::IpoptRunner, "ipopt", "1.0.0",
                        "Ipopt interior-point NLP solver (exact or limited-memory Hessian, primal-dual warm start)",
                        pcmpc::plugins::ipoptOptions())
