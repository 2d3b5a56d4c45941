// Unit: framework/design -- case study 1's bi-level stack designed from C++ values, without a
// file: its tubes and sets against DESIGN.md's reference values, and against the same design made
// by the JSON loader from examples/cs1-linear.json (the same numbers, and the same closed loop).
#include <gtest/gtest.h>

#include <cmath>

#include "config/hierarchy.hpp"
#include "design/designer.hpp"
#include "plugin/registry.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using sets::Polytope;

namespace {

const MatrixXd kA = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
const MatrixXd kB = (MatrixXd(2, 1) << 0, 1).finished();
const MatrixXd kChildK = (MatrixXd(1, 2) << -0.2054, -0.7835).finished();
const MatrixXd kParentK = (MatrixXd(1, 2) << -0.0057, -0.11).finished();

design::System cs1System() {
  design::System s;
  s.model = std::make_shared<model::LinearModel>(kA, kB, "double integrator");
  s.X = Polytope::box((VectorXd(2) << -50, -1e4).finished(), (VectorXd(2) << 1e4, 1e4).finished());
  s.U = Polytope::box(VectorXd::Constant(1, -5), VectorXd::Constant(1, 5));
  s.W = Polytope::box(VectorXd::Constant(2, -1), VectorXd::Constant(2, 1));
  s.Q = MatrixXd::Identity(2, 2);
  s.R = MatrixXd::Identity(1, 1);
  return s;
}

// A linear level on the system's model, its solver and tube designer made from plugins by name.
design::LevelChoice level(const design::System& sys, plugin::Registry& reg, const std::string& name, int horizon, const MatrixXd& K,
                          const std::string& designer, const nlohmann::json& designerOptions) {
  design::LevelChoice c;
  hierarchy::LevelSpec& s = c.spec;
  s.name = name;
  s.model = sys.model;
  s.linear = true;
  s.A = c.A = kA;
  s.B = c.B = kB;
  s.horizon = horizon;
  s.target = VectorXd::Zero(2);
  s.vss = design::steadyInput(*s.model, s.target, "");
  s.Q = sys.Q;
  s.R = sys.R;
  s.qp = reg.create<solver::QpSolver>("dense-active-set", nlohmann::json::object());
  c.ancillary.K = K;
  c.designer = reg.create<tube::TubeDesigner>(designer, designerOptions);
  c.designerName = designer;
  c.designerKey = designer + designerOptions.dump();
  return c;
}

// examples/cs1-linear.json's "parent-child", written as values.
design::ControllerChoice cs1Stack(const design::System& sys, plugin::Registry& reg) {
  design::ControllerChoice c;
  c.name = "parent-child";
  c.type = design::ControllerType::Stack;
  design::LevelChoice child = level(sys, reg, "parent-child/child", 12, kChildK, "mrpi-outer", {{"epsilon", 0.01}});
  child.isChild = true;
  design::LevelChoice parent =
      level(sys, reg, "parent-child/parent 1", 120, kParentK, "max-invariant", {{"box", {76.77, 11.55}}, {"input", {0.86}}});
  parent.needTerminal = true;
  parent.spec.blocking = 4;
  parent.spec.updateEvery = 6;
  parent.spec.target = (VectorXd(2) << 40, 0).finished();
  parent.spec.vss = design::steadyInput(*parent.spec.model, parent.spec.target, "");
  parent.terminal = design::TerminalKind::MaxInvariant;
  parent.terminalGain = design::Gain{kParentK, {}, {}, "", "the terminal gain"};
  design::LevelChoice secondary = level(sys, reg, "parent-child/secondary", 10, kChildK, "mrpi-outer", {{"epsilon", 0.01}});
  secondary.isChild = secondary.needTerminal = true;
  secondary.terminal = design::TerminalKind::MaxInvariant;
  secondary.terminalSymmetric = true;
  secondary.terminalGain = design::Gain{std::nullopt, sys.Q, sys.R, "", "the terminal gain"};
  c.levels.push_back(std::move(child));
  c.levels.push_back(std::move(parent));
  c.secondary = std::move(secondary);
  return c;
}

void expectSameBox(const design::Box& a, const design::Box& b, const std::string& what) {
  ASSERT_EQ(a.empty, b.empty) << what;
  EXPECT_EQ(a.facets, b.facets) << what;
  EXPECT_LT((a.lower - b.lower).lpNorm<Eigen::Infinity>(), 1e-9 * (1 + a.lower.lpNorm<Eigen::Infinity>())) << what;
  EXPECT_LT((a.upper - b.upper).lpNorm<Eigen::Infinity>(), 1e-9 * (1 + a.upper.lpNorm<Eigen::Infinity>())) << what;
}

}  // namespace

TEST(Design, CaseStudy1FromValuesMatchesDesignReferenceValues) {
  plugin::Registry reg;
  const design::System sys = cs1System();
  design::ControllerChoice choice = cs1Stack(sys, reg);
  design::checkStack(choice);
  design::Designer designer(sys, (VectorXd(2) << 2700, 0).finished());
  const design::ControllerDesign d = designer.design(choice);
  ASSERT_EQ(d.report.levels.size(), 2u);  // top first
  const design::LevelReport& child = d.report.levels[1];
  // DESIGN.md: the minimal RPI set has max |e1| = 9.1172, max |e2| = 3.5371, max |K e| = 2.0932;
  // the epsilon-outer approximation is about 1-2 % larger, and the paper's tightened bounds are
  // z1 >= -40.77, |v| <= 2.86
  EXPECT_GE(child.maxAbsE(0), 9.1172 - 1e-4);
  EXPECT_LE(child.maxAbsE(0), 9.1172 * 1.02);
  EXPECT_GE(child.maxAbsE(1), 3.5371 - 1e-4);
  EXPECT_LE(child.maxAbsE(1), 3.5371 * 1.02);
  EXPECT_GE(child.maxAbsKe(0), 2.0932 - 1e-4);
  EXPECT_LE(child.maxAbsKe(0), 2.0932 * 1.02);
  // X (-) E and U (-) K E of boxes: the bounds move by the tube's extent (paper eqs. state, input);
  // the paper's -40.77 and 2.86 lie between the exact mRPI's and ours (its approximation is coarser)
  EXPECT_NEAR(child.tightenedState.lower(0), -50 + child.maxAbsE(0), 1e-9);
  EXPECT_NEAR(child.tightenedInput.upper(0), 5 - child.maxAbsKe(0), 1e-9);
  EXPECT_LE(child.tightenedState.lower(0), -40.77);
  EXPECT_GE(child.tightenedInput.upper(0), 2.86);
  EXPECT_EQ(child.tube.guarantee.state, tube::Guarantee::Certified) << child.tube.guarantee.note;
  EXPECT_TRUE(d.report.levels[0].tube.certificate.robustlyInvariant);
  // the secondary's tube is the Child's (the same designer, options, model, gain and W): designed once
  ASSERT_TRUE(d.report.secondary);
  EXPECT_EQ(d.report.secondary->tube.report.sameAs, "parent-child/child");
  // EP_stability: 16 of the 22 vertices of r (+) E_P are steerable by the secondary (N = 10) into
  // its terminal set (docs/results.md; with N = 11 all 22), and x0 lies in the Parent's feasible region
  ASSERT_TRUE(d.report.levels[0].epStability);
  const design::EpStability& ep = *d.report.levels[0].epStability;
  EXPECT_EQ(ep.checkedAgainst, "parent-child/secondary");
  EXPECT_EQ(ep.verticesChecked, 22);
  EXPECT_EQ(ep.verticesSteerable, 16);
  EXPECT_EQ(ep.verticesNotSteerable.size(), 6u);
  EXPECT_FALSE(ep.shown);
  EXPECT_EQ(designer.warnings().size(), 1u);
  ASSERT_TRUE(d.report.ray);
  EXPECT_TRUE(d.report.ray->x0Feasible);
  EXPECT_TRUE(design::checkInitialState({&d.report}, (VectorXd(2) << 2700, 0).finished()).empty());
}

TEST(Design, FromValuesEqualsTheLoadersDesignOfTheExampleFile) {
  plugin::Registry reg;
  const design::System sys = cs1System();
  design::ControllerChoice choice = cs1Stack(sys, reg);
  design::Designer designer(sys, (VectorXd(2) << 2700, 0).finished());
  design::ControllerDesign d = designer.design(choice);
  config::Setup s = config::loadSetup(json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs1-linear.json"), "", {"parent-child"});
  const design::ControllerReport& f = s.controllers.at(0).report;
  ASSERT_EQ(f.levels.size(), d.report.levels.size());
  for (size_t l = 0; l < f.levels.size(); ++l) {
    const auto& a = f.levels[l];
    const auto& b = d.report.levels[l];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.K, b.K);
    EXPECT_EQ(a.Kf, b.Kf);
    EXPECT_LT((a.P - b.P).lpNorm<Eigen::Infinity>(), 1e-9 * a.P.lpNorm<Eigen::Infinity>());
    expectSameBox(a.tubeBox, b.tubeBox, a.name + " tube");
    expectSameBox(a.tightenedState, b.tightenedState, a.name + " X");
    expectSameBox(a.tightenedInput, b.tightenedInput, a.name + " V");
    ASSERT_EQ(a.terminalBox.has_value(), b.terminalBox.has_value()) << a.name;
    if (a.terminalBox) expectSameBox(*a.terminalBox, *b.terminalBox, a.name + " terminal set");
  }
  ASSERT_TRUE(f.secondary && d.report.secondary);
  expectSameBox(*f.secondary->terminalBox, *d.report.secondary->terminalBox, "secondary terminal set");
  EXPECT_NEAR(f.ray->distance, d.report.ray->distance, 1e-6 * f.ray->distance);
  // the same closed loop: the same inputs from the same states for 20 steps (no disturbance)
  hierarchy::StackController& ca = *s.controllers.at(0).controller;
  hierarchy::StackController& cb = *d.controller;
  VectorXd x = s.simulation.x0;
  for (long k = 0; k < 20; ++k) {
    const hierarchy::StepRecord ra = ca.step(k, x), rb = cb.step(k, x);
    ASSERT_EQ(ra.phaseName(), rb.phaseName()) << "k = " << k;
    ASSERT_LT((ra.u - rb.u).lpNorm<Eigen::Infinity>(), 1e-9) << "k = " << k;
    x = kA * x + kB * ra.u;
  }
}

TEST(Design, ALongerSecondaryShowsTheHandOverCondition) {
  plugin::Registry reg;
  const design::System sys = cs1System();
  design::ControllerChoice choice = cs1Stack(sys, reg);
  choice.secondary->spec.horizon = 11;
  design::Designer designer(sys, (VectorXd(2) << 2700, 0).finished());
  const design::ControllerDesign d = designer.design(choice);
  const design::EpStability& ep = *d.report.levels[0].epStability;
  EXPECT_TRUE(ep.shown) << ep.reason;
  EXPECT_EQ(ep.verticesSteerable, 22);
  EXPECT_TRUE(designer.warnings().empty());
}

TEST(Design, StackRulesNameTheLevelThatBreaksThem) {
  plugin::Registry reg;
  const design::System sys = cs1System();
  design::ControllerChoice choice = cs1Stack(sys, reg);
  choice.levels[1].pointer = "/my/parent";
  choice.levels[1].spec.updateEvery = 108;  // M_P must be below N_P - N_C = 120 - 12
  try {
    design::checkStack(choice);
    FAIL() << "update_every = 108 accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/my/parent/update_every");
    EXPECT_NE(std::string(e.what()).find("120 - 12 = 108"), std::string::npos) << e.what();
  }
  choice.levels[1].spec.updateEvery = 5;
  choice.levels[0].spec.updateEvery = 2;  // 5 is not a multiple of the Child's 2
  EXPECT_THROW(design::checkStack(choice), ConfigError);
}


// The hand-over needs the Child's target inside r (+) E_P (its nominal settles there): a Parent
// target 200 away from the Child's is warned about, naming both levels; cs1's 40 is not.
TEST(Design, AChildTargetOutsideTheParentTubeAtItsTargetIsWarnedAbout) {
  plugin::Registry reg;
  const design::System sys = cs1System();
  design::ControllerChoice choice = cs1Stack(sys, reg);
  choice.secondary->spec.horizon = 11;
  choice.levels.back().spec.target = (VectorXd(2) << 200, 0).finished();
  design::Designer designer(sys, (VectorXd(2) << 2700, 0).finished());
  designer.design(choice);
  int found = 0;
  for (const std::string& w : designer.warnings())
    found += w.find("parent-child/parent 1: the target of parent-child/child lies 123.2 outside r (+) E") != std::string::npos;
  EXPECT_EQ(found, 1);
  // the example's targets (Parent [40, 0], Child [0, 0]): no such warning
  design::Designer ok(sys, (VectorXd(2) << 2700, 0).finished());
  design::ControllerChoice c2 = cs1Stack(sys, reg);
  c2.secondary->spec.horizon = 11;
  ok.design(c2);
  EXPECT_TRUE(ok.warnings().empty());
}

// A nonlinear model's steady input at a target is that of the model, not of its linear part:
// case study 2's x1+ = x2, x2+ = sin x1 + u keeps r = (c, c) with u = c - sin c, whereas its linear
// part (A = [0 1; 0.46 0]) would give 0.54 c. A point that is no steady state is refused, with the
// best input found and what it leaves.
TEST(Design, ANonlinearTargetGetsTheModelsSteadyInputNotItsLinearParts) {
  plugin::Registry reg;
  const auto m = reg.create<model::Model>("cs2-sine", {});
  for (const double c : {0.5, -1.2, 2.0}) {
    const VectorXd r = (VectorXd(2) << c, c).finished();
    const VectorXd v = design::steadyInput(*m, r, "/target");
    ASSERT_EQ(v.size(), 1);
    EXPECT_NEAR(v(0), c - std::sin(c), 1e-9) << c;
    EXPECT_LE((m->step(r, v) - r).lpNorm<Eigen::Infinity>(), 1e-9);
  }
  try {
    design::steadyInput(*m, (VectorXd(2) << 0.5, 0.4).finished(), "/controllers/tmpc/target");  // x1+ = x2 needs r1 = r2
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.pointer(), "/controllers/tmpc/target");
    EXPECT_NE(std::string(e.what()).find("not a steady state of model 'cs2-sine'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("leaves |f(r, v) - r| = 0.1"), std::string::npos) << e.what();
  }
}

// A tube with a model-error bound rejects W (+) R, R the sampled model error (designer.cpp's
// designWithModelError): for case study 1's tube MPC on the plant's own linear model R = {0}, so the
// tube must still hold the minimal RPI set of A_K and W, whose extent is DESIGN.md's reference
// (max |e1| = 9.1172, max |e2| = 3.5371, max |K e| = 2.0932), and only a few per cent more.
TEST(Design, AModelErrorTubeStillRejectsTheSystemsDisturbance) {
  json::Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs1-linear.json");
  c["controllers"]["tmpc"]["tube"]["model_error"] = json::Json::object();
  const config::Setup s = config::loadSetup(c, "", {"tmpc"});
  ASSERT_EQ(s.controllers.size(), 1u);
  const design::LevelReport& l = s.controllers[0].report.levels.at(0);
  ASSERT_TRUE(l.tube.modelErrorBounded);
  EXPECT_GE(l.maxAbsE(0), 9.1172 - 1e-3);
  EXPECT_LE(l.maxAbsE(0), 9.1172 * 1.02);
  EXPECT_GE(l.maxAbsE(1), 3.5371 - 1e-3);
  EXPECT_LE(l.maxAbsE(1), 3.5371 * 1.02);
  EXPECT_GE(l.maxAbsKe(0), 2.0932 - 1e-3);
  // and the tightened sets move by that extent (paper eqs. state_TMPC, input_TMPC)
  EXPECT_NEAR(l.tightenedState.lower(0), -50 + l.maxAbsE(0), 1e-9);
  EXPECT_NEAR(l.tightenedInput.upper(0), 5 - l.maxAbsKe(0), 1e-9);
}

// A Parent's hand-given W^P (its tube designer's `disturbance`) is checked against the gap between
// the model below and the Parent's prediction, f_below(x, u) - (A x + B u), over the box the level
// below stays in: case study 2's gap is sin x1 - 0.46 x1 in x2 (2.79 at |x1| = 4 pi / 3, computed
// here in closed form), which the paper's 0.4 does not cover: 'none'. A W^P that covers the gap
// makes the Parent 'sampled' (the gap above a nonlinear level is sampled, not proven); above a
// linear level with the same (A, B) the gap is 0 exactly: 'certified'.
TEST(Design, AParentsDisturbanceIsCheckedAgainstTheGapToTheModelBelow) {
  json::Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs2-nonlinear.json");
  {
    const config::Setup s = config::loadSetup(c, "", {"parent-child"});
    const auto& parent = s.controllers[0].controller->level(1).spec();
    EXPECT_EQ(parent.tube.guarantee.state, tube::Guarantee::None) << parent.tube.guarantee.note;
    const double x1 = 4.0 * M_PI / 3.0, gap = std::abs(std::sin(x1) - 0.46 * x1);  // the largest |x1| the Child reaches
    EXPECT_NEAR(gap, 2.79, 0.01);
    char want[32];
    std::snprintf(want, sizeof want, "%.4g", gap);
    EXPECT_NE(parent.tube.guarantee.note.find(want), std::string::npos) << parent.tube.guarantee.note << " (want " << want << ")";
    bool warned = false;
    for (const auto& w : s.warnings) warned = warned || w.find("parent 1") != std::string::npos && w.find("does not cover") != std::string::npos;
    EXPECT_TRUE(warned);
  }
  // the Child kept to |x_i| <= 2: there max |sin x1 - 0.46 x1| = 0.385 (at cos x1 = 0.46), inside
  // the paper's 0.4: covered, by samples
  c["controllers"]["parent-child"]["levels"][1]["state_set"] = {{"half_widths", {2.0, 2.0}}};
  c["simulation"]["x0"] = {1.0, 1.0};
  {
    const config::Setup s = config::loadSetup(c, "", {"parent-child"});
    const auto& parent = s.controllers[0].controller->level(1).spec();
    EXPECT_EQ(parent.tube.guarantee.state, tube::Guarantee::Sampled) << parent.tube.guarantee.note;
    const double x1 = std::acos(0.46);
    EXPECT_NEAR(std::sin(x1) - 0.46 * x1, 0.385, 0.001);
  }
  json::Json lin = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs1-linear.json");
  {
    const config::Setup s = config::loadSetup(lin, "", {"parent-child"});
    EXPECT_EQ(s.controllers[0].controller->level(1).spec().tube.guarantee.state, tube::Guarantee::Certified);
  }
  // a Parent predicting with another linear model than the Child's: the exact affine gap
  // (A_b - A) x + (B_b - B) u over the Child's box is not covered by a W^P of {0}
  lin["controllers"]["parent-child"]["levels"][0]["model"] = {{"plugin", "linear"},
                                                              {"options", {{"A", {{1, 1}, {0, 1.001}}}, {"B", {{0}, {1}}}}}};
  {
    const config::Setup s = config::loadSetup(lin, "", {"parent-child"});
    const auto& g = s.controllers[0].controller->level(1).spec().tube.guarantee;
    EXPECT_EQ(g.state, tube::Guarantee::None) << g.note;
    EXPECT_NE(g.note.find("exact: both linear"), std::string::npos) << g.note;
  }
}
