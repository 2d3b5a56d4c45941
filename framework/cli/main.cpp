// pcmpc command-line tool.
#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "control/lqr.hpp"
#include "plugin/registry.hpp"
#include "sets/controllable.hpp"
#include "sets/invariant.hpp"
#include "sets/mrpi.hpp"
#include "util/error.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using namespace pcmpc;

int usage() {
  std::fprintf(stderr,
               "usage: pcmpc <command> [options]\n"
               "commands:\n"
               "  cs1-sets     print case study 1's tube, tightened constraints and terminal set\n"
               "  plugins      list the plugins found on the search path, with their options\n"
               "options: --verbose\n");
  return 2;
}

int listPlugins() {
  const plugin::Registry reg;
  std::vector<std::string> problems;
  const auto all = reg.list(&problems);
  std::printf("search path:\n");
  for (const auto& p : reg.searchPath()) std::printf("  %s\n", p.c_str());
  std::printf("\n%-14s %-20s %-8s %s\n", "family", "name", "version", "description");
  for (const auto& d : all) {
    std::printf("%-14s %-20s %-8s %s\n", plugin::toString(d.family), d.name.c_str(), d.version.c_str(), d.description.c_str());
    if (d.optionsSchema.contains("properties"))
      for (auto it = d.optionsSchema["properties"].begin(); it != d.optionsSchema["properties"].end(); ++it) {
        const auto& o = it.value();
        std::string type = o.contains("type") ? o["type"].dump() : (o.contains("enum") ? o["enum"].dump() : "any");
        std::string def = o.contains("default") ? " = " + o["default"].dump() : " (required)";
        std::printf("    %-18s %-10s%s  %s\n", it.key().c_str(), type.c_str(), def.c_str(), o.value("description", "").c_str());
      }
  }
  for (const auto& p : problems) std::printf("not loadable: %s\n", p.c_str());
  return 0;
}

int cs1Sets() {
  MatrixXd A(2, 2), B(2, 1);
  A << 1, 1, 0, 1;
  B << 0, 1;
  const auto lqr10 = control::dlqr(A, B, MatrixXd::Identity(2, 2), MatrixXd::Constant(1, 1, 10.0));
  const auto lqr1 = control::dlqr(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  MatrixXd K(1, 2);
  K << -0.2054, -0.7835;
  const sets::Polytope W = sets::Polytope::symmetricBox(VectorXd::Ones(2));
  const sets::MrpiOuter E(A + B * K, W, {1e-4, 5000});
  const sets::Polytope X = sets::Polytope::box(VectorXd((VectorXd(2) << -50, -10000).finished()),
                                               VectorXd((VectorXd(2) << 10000, 10000).finished()));
  const sets::Polytope U = sets::Polytope::symmetricBox(VectorXd::Constant(1, 5.0));
  std::printf("Case study 1: double integrator, W = [-1,1]^2, K = [%.4f, %.4f]\n", K(0, 0), K(0, 1));
  std::printf("  dlqr(Q=I, R=10): K = [%.4f, %.4f]\n", lqr10.K(0, 0), lqr10.K(0, 1));
  std::printf("  dlqr(Q=I, R=1):  P = [%.3f %.3f; %.3f %.3f]\n", lqr1.P(0, 0), lqr1.P(0, 1), lqr1.P(1, 0), lqr1.P(1, 1));
  std::printf("Tube E (mRPI outer approximation, epsilon=%.0e): s = %d, alpha = %.3e\n", E.epsilon(), E.terms(), E.alpha());
  std::printf("  max |e1| = %.4f, max |e2| = %.4f, max |K e| = %.4f\n", E.support(VectorXd::Unit(2, 0)),
              E.support(VectorXd::Unit(2, 1)), E.support(K.row(0).transpose()));
  const sets::Polytope Xt = X.pontryagin(E);
  const double kE = E.support(K.row(0).transpose());
  std::printf("Tightened constraints X (-) E, U (-) K E:\n");
  std::printf("  %.2f <= z1 <= %.2f,  %.2f <= z2 <= %.2f,  |v| <= %.2f\n", -Xt.h()(1), Xt.h()(0), -Xt.h()(3), Xt.h()(2),
              5.0 - kE);
  std::printf("  (paper: -40.77 <= z1 <= 9990.77, |z2| <= 9996.41, |v| <= 2.86)\n");
  const sets::Polytope V = sets::Polytope::symmetricBox(VectorXd::Constant(1, 5.0 - kE));
  // Terminal set on the symmetric part |z1| <= 40.77 as in the paper, with the LQR(Q=I,R=1) gain.
  const double z1 = std::min(Xt.h()(1), Xt.h()(0));
  const sets::Polytope Xs = sets::Polytope::symmetricBox(VectorXd((VectorXd(2) << z1, Xt.h()(2)).finished()));
  const auto O = sets::maxPositiveInvariant(A + B * lqr1.K, sets::feedbackAdmissible(Xs, V, lqr1.K));
  const auto bb = O.set.boundingBox();
  std::printf("Terminal set (max. positively invariant, K_f = dlqr(Q=I,R=1)): %ld facets, determined at k* = %d\n",
              static_cast<long>(O.set.numConstraints()), O.determinedness);
  std::printf("  bounding box: [%.2f, %.2f] x [%.2f, %.2f]\n", bb.first(0), bb.second(0), bb.first(1), bb.second(1));
  sets::LinearMpcSpec spec{A, B, 60, 1, Xt, V, O.set, E.polytope()};
  const auto ray = sets::rayShoot(spec, VectorXd::Zero(2), VectorXd::Unit(2, 0));
  std::printf("TMPC (N = 60) largest start x1 at zero velocity (ray shooting): %.1f\n", ray.t);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  spdlog::set_level(spdlog::level::warn);
  std::vector<std::string> rest;
  for (const auto& a : args) {
    if (a == "--verbose" || a == "-v")
      spdlog::set_level(spdlog::level::debug);
    else
      rest.push_back(a);
  }
  if (rest.empty()) return usage();
  try {
    if (rest[0] == "cs1-sets") return cs1Sets();
    if (rest[0] == "plugins") return listPlugins();
    std::fprintf(stderr, "pcmpc: unknown command '%s'\n", rest[0].c_str());
    return usage();
  } catch (const pcmpc::Error& e) {
    std::fprintf(stderr, "pcmpc: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pcmpc: internal error: %s\n", e.what());
    return 3;
  }
}
