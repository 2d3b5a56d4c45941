// pcmpc check-model (cli/command.hpp: the command table, the arguments).
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cli/command.hpp"
#include "config/hierarchy.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "util/error.hpp"

namespace pcmpc::cli {

namespace fs = std::filesystem;

// pcmpc check-model NAME [--options JSON] [--box HALF_WIDTHS]: a model plugin's self-check.
int cmdCheckModel(const Args& a) {
  auto parseArg = [](const std::string& what, const std::string& text) {
    try {
      return json::parseText(text, what);
    } catch (const Error& e) {
      throw UsageError(e.what());  // "--options:1:2: not valid JSON: ..."
    }
  };
  const json::Json opts = a.options.empty() ? json::Json::object() : parseArg("--options", a.options);
  const json::Json boxArg = a.box.empty() ? json::Json() : parseArg("--box", a.box);
  const plugin::Registry reg;
  const auto m = reg.create<model::Model>(a.config, opts, "/options");
  const Eigen::Index n = m->nx(), nu = m->nu();
  const Eigen::VectorXd box = a.box.empty() ? Eigen::VectorXd::Ones(n) : json::readVector(boxArg, "--box", n);
  std::printf("model %s: %ld states, %ld inputs, Jacobians: %s, sampling time %g s\n", m->name().c_str(), static_cast<long>(n),
              static_cast<long>(nu), model::toString(m->jacobianKind()), m->samplingTime());
  const double worst = model::jacobianDisagreement(*m, box);
  const bool jacOk = worst < 1e-5;
  std::printf("Jacobians vs central differences (20 points in the box): worst relative difference %.2e  %s\n", worst,
              jacOk ? "ok" : "DISAGREE");
  const auto st = m->structure();
  const auto [A0, B0] = m->linearize(Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(nu));
  const Eigen::MatrixXd A = st ? st->A : A0;
  const Eigen::VectorXd g0 = m->step(Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(nu));
  const bool g0ok = g0.lpNorm<Eigen::Infinity>() < 1e-9;
  std::printf("g(0) = f(0, 0) = [%s]  %s\n", [&] {
    std::string t;
    for (Eigen::Index i = 0; i < n; ++i) t += (i ? ", " : "") + std::to_string(g0(i));
    return t;
  }().c_str(), g0ok ? "ok" : "NONZERO (the origin is not an equilibrium)");
  const auto nb = model::estimateNonlinearity(*m, A, -box, box, n <= 2 ? 201 : 15);
  std::printf("g(x) = f(x, 0) - A x over the box (%s): max |g_i| = [", st ? "A from the model's structure" : "A = linearisation at 0");
  for (Eigen::Index i = 0; i < n; ++i) std::printf("%s%.4g", i ? ", " : "", nb.maxAbs(i));
  std::printf("], Lipschitz estimate %.4g (sampled: a lower bound)\n", nb.lipschitz);
  std::printf("linearisation at the origin:\n  A =\n");
  for (Eigen::Index i = 0; i < n; ++i) {
    std::printf("   ");
    for (Eigen::Index j = 0; j < n; ++j) std::printf(" %10.5g", A0(i, j));
    std::printf("\n");
  }
  std::printf("  B =\n");
  for (Eigen::Index i = 0; i < n; ++i) {
    std::printf("   ");
    for (Eigen::Index j = 0; j < nu; ++j) std::printf(" %10.5g", B0(i, j));
    std::printf("\n");
  }
  return jacOk && g0ok ? 0 : 5;
}

extern const Command kCheckModelCommand;
const Command kCheckModelCommand = {"check-model", "check-model NAME [--options JSON] [--box JSON]",
       "Jacobians vs differences, g(0), Lipschitz estimate, linearisation",
       "Loads the model plugin NAME and checks it: Jacobians against central differences at 20\n"
       "points of the box, g(0) = f(0, 0) = 0, max |g_i| and a Lipschitz estimate of\n"
       "g(x) = f(x, 0) - A x over the box, and prints the linearisation at the origin.\n"
       "\n"
       "arguments:\n"
       "  NAME                 model plugin name (see `pcmpc plugins`)\n"
       "options:\n"
       "  --options JSON       the plugin's options, a JSON object (default {}); errors name /options/<key>\n"
       "  --box JSON           half-widths of the state box, one per state (default 1 each; the\n"
       "                       inputs are drawn from |u_j| <= 1)\n"
       "writes: stdout only.\n"
       "exit: 5 when the Jacobians disagree (DISAGREE) or g(0) is not zero.\n",
       {"--options", "--box"},
    cmdCheckModel};

}  // namespace pcmpc::cli
