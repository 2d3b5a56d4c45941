// Unit: framework/design -- the reach a controller reports (ray shooting, sets.json's
// "ray_distance", the start-up line "largest start along x0's direction").
//
// Independence. The reach is an LP over the condensed problem (sets::rayShoot on design::mpcSpec);
// here it is checked against the level's own first problem, hierarchy::Level::solve at k = 0 from
// x = t d, by bisection on t: the reported reach must be exact or conservative, never above the
// largest t the level's own solver finds feasible (relative 1e-6: the LP's and the QP's
// tolerances). Each example's top level is taken, among them a Parent whose tube absorbed a
// sampled model-error bound (cart-pole: its z_0 must lie in X as well, LevelSpec::initialStateInX).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "config/hierarchy.hpp"
#include "hierarchy/level.hpp"
#include "json/json.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using Eigen::VectorXd;

namespace {

json::Json example(const std::string& file) { return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/" + file); }

std::string vecText(const VectorXd& v) {
  std::string t;
  char b[32];
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    std::snprintf(b, sizeof b, "%s%.10g", i ? ", " : "", v(i));
    t += b;
  }
  return "[" + t + "]";
}

// Whether the level's own problem, as the top level at k = 0, is feasible from x (solved: yes;
// infeasible: no; anything else is no answer and fails the test).
bool feasibleFrom(hierarchy::Level& level, const VectorXd& x) {
  hierarchy::LevelRequest req;
  req.k = 0;
  req.anchor = x;
  req.warmStartState = x;
  const hierarchy::LevelResult r = level.solve(req);
  if (r.status == hierarchy::LevelStatus::Solved) return true;
  if (r.status != hierarchy::LevelStatus::Infeasible) std::printf("  at x = %s: %s\n", vecText(x).c_str(), r.describe().c_str());
  return false;
}

// The largest t with t d feasible for the level's own problem, by bisection to 1e-9 relative,
// from a feasible t0 (every t between the ends is feasible: the feasible region is convex).
double bisectFar(hierarchy::Level& level, const VectorXd& d, double t0, double guess) {
  EXPECT_TRUE(feasibleFrom(level, t0 * d)) << "t0 = " << t0;
  double lo = t0, hi = std::max(guess, t0 + 1e-6) * 1.5;
  for (int i = 0; i < 40 && feasibleFrom(level, hi * d); ++i) {
    lo = hi;
    hi *= 2.0;
  }
  while (hi - lo > 1e-9 * hi) {
    const double mid = 0.5 * (lo + hi);
    (feasibleFrom(level, mid * d) ? lo : hi) = mid;
  }
  return lo;
}
// The smallest such t (0 when the origin is feasible).
double bisectNear(hierarchy::Level& level, const VectorXd& d, double t0) {
  if (feasibleFrom(level, VectorXd::Zero(d.size()))) return 0.0;
  double lo = 0.0, hi = t0;
  while (hi - lo > 1e-9 * hi) {
    const double mid = 0.5 * (lo + hi);
    (feasibleFrom(level, mid * d) ? hi : lo) = mid;
  }
  return hi;
}

struct Case {
  std::string file, controller;
};

// A stable linear system whose reach along x1 is bounded by z_0 in X: a TMPC whose tube absorbed a
// (here zero) model-error bound constrains z_0 too (LevelSpec::initialStateInX). z_1 = 0.5 z_0 + v
// alone would allow z_0 up to about 2 (|v| <= 0.1); z_0 in X allows about 1 - |e|.
json::Json stableSystem() {
  return json::Json::parse(R"({
    "system": {"model": {"plugin": "linear", "options": {"A": [[0.5, 0], [0, 0.5]], "B": [[1, 0], [0, 1]]}},
               "state_bounds": {"lower": [-1, -1], "upper": [1, 1]}, "input_bounds": {"lower": [-0.2, -0.2], "upper": [0.2, 0.2]},
               "disturbance": {"lower": [-0.01, -0.01], "upper": [0.01, 0.01]}},
    "cost": {"Q": [[1, 0], [0, 1]], "R": [[1, 0], [0, 1]]},
    "controllers": {"tmpc": {"type": "tmpc", "horizon": 5, "ancillary": {"K": [[0, 0], [0, 0]]},
                             "tube": {"designer": "mrpi-outer", "model_error": {}}, "terminal": {"set": "max-invariant"}}},
    "simulation": {"x0": [0.9, 0], "steps": 5}})");
}

}  // namespace

TEST(Reach, TheReportedReachNeverExceedsTheLevelsOwnFirstProblem) {
  const std::vector<Case> cases = {{"cs1-linear.json", "tmpc"},          {"cs1-linear.json", "parent-child"},
                                   {"cs2-nonlinear.json", "parent-child"}, {"cart-pole.json", "parent-child"},
                                   {"triple-integrator.json", "three-level"}, {"point-mass-2d.json", "parent-child"},
                                   {"stable", "tmpc"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file + " " + c.controller);
    auto s = config::loadSetup(c.file == "stable" ? stableSystem() : example(c.file), "", {c.controller});
    ASSERT_EQ(s.controllers.size(), 1u);
    const auto& cs = s.controllers[0];
    ASSERT_TRUE(cs.report.ray.has_value());
    const design::RayDistance& ray = *cs.report.ray;
    ASSERT_GT(ray.distance, 0.0);
    hierarchy::Level top = cs.controller->level(cs.controller->numLevels() - 1);
    const double mid = 0.5 * (ray.nearest + ray.distance);
    const double far = bisectFar(top, ray.direction, mid, ray.distance), near = bisectNear(top, ray.direction, mid);
    std::printf("%s %s: reported [%.10g, %.10g], the level's own problem [%.10g, %.10g]\n", c.file.c_str(), c.controller.c_str(), ray.nearest,
                ray.distance, near, far);
    EXPECT_LE(ray.distance, far * (1 + 1e-6)) << "the reported reach overestimates the level's own problem";
    EXPECT_GE(ray.nearest, near * (1 - 1e-6)) << "the reported near end lies outside the level's own problem";
    EXPECT_EQ(ray.feasibleAtOrigin, near == 0.0);
  }
}
