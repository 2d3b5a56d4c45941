// Unit: framework/hierarchy/level -- one level's problem, checked against a second QP solver,
// the warm start of Theorem 2 and the block structure.
#include <gtest/gtest.h>

#include <random>

#include "config/hierarchy.hpp"
#include "hierarchy/level.hpp"
#include "plugin/registry.hpp"
#include "test_config.hpp"

using namespace pcmpc;
using Eigen::VectorXd;

namespace {
json::Json cs1() { return json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs1-linear.json"); }
// cs1's Parent twice: with its own solver, and with Ipopt as the independent second solver.
struct TwoParents {
  config::Setup sa, sb;
  hierarchy::Level dense() const { return sa.controllers[0].controller->level(1); }
  hierarchy::Level ipopt() const { return sb.controllers[0].controller->level(1); }
};
TwoParents twoParents() {
  json::Json b = cs1();
  b["controllers"]["parent-child"]["levels"][0]["solver"] = {{"plugin", "ipopt"}, {"options", {{"tolerance", 1e-10}}}};
  return {config::loadSetup(cs1(), "", {"parent-child"}), config::loadSetup(b, "", {"parent-child"})};
}
}  // namespace

TEST(Level, ParentPlanAgreesWithIpoptQp) {
  const TwoParents two = twoParents();
  hierarchy::Level pa = two.dense();
  hierarchy::Level pb = two.ipopt();
  hierarchy::LevelRequest req;
  req.k = 3;  // a partial first block (blocks anchored to absolute time)
  req.anchor = (VectorXd(2) << 2700, -3).finished();
  const auto ra = pa.solve(req), rb = pb.solve(req);
  ASSERT_TRUE(ra.solved) << ra.describe();
  ASSERT_TRUE(rb.solved) << rb.describe();
  EXPECT_LT((ra.plan.z - rb.plan.z).lpNorm<Eigen::Infinity>(), 1e-3 * 2700);
  EXPECT_LT((ra.plan.v - rb.plan.v).lpNorm<Eigen::Infinity>(), 1e-3);
  EXPECT_LE(pa.violation(req, ra.plan), 1e-7);
  // inputs are constant on blocks of 4 anchored to absolute time: k = 3 is the end of block 0
  EXPECT_NEAR(ra.plan.v(0, 1), ra.plan.v(0, 4), 1e-12);  // times 4..7 share a block
  EXPECT_NEAR(ra.plan.v(0, 2), ra.plan.v(0, 3), 1e-12);
  EXPECT_NEAR(ra.plan.v(0, 5), ra.plan.v(0, 8), 1e-12);  // times 8..11
}

// Asynchronous Parent (DESIGN section 8): z_0 fixed to the Parent's own earlier prediction. Checked
// against Ipopt on the same request, against the free problem (fixing z_0 can only cost more), and
// the plan starts exactly there.
TEST(Level, AFixedInitialStateIsAnEqualityThatIpoptAgreesWith) {
  const TwoParents two = twoParents();
  hierarchy::Level pa = two.dense();
  hierarchy::Level pb = two.ipopt();
  hierarchy::LevelRequest first;
  first.anchor = two.sa.simulation.x0;
  const auto r0 = pa.solve(first);
  ASSERT_TRUE(r0.solved) << r0.describe();
  hierarchy::LevelRequest req;  // the plan for k = 6 (launched at k = 3 with a delay of 3)
  req.k = 6;
  req.anchor = r0.plan.state(req.k);
  req.warmStartState = req.anchor;
  req.previous = &r0.plan;
  req.fixInitialState = true;
  hierarchy::LevelRequest freeReq = req;
  freeReq.fixInitialState = false;  // anchor in {z_0} (+) E: z_0 free within the tube
  const auto ra = pa.solve(req), rb = pb.solve(req), rf = pa.solve(freeReq);
  ASSERT_TRUE(ra.solved) << ra.describe();
  ASSERT_TRUE(rb.solved) << rb.describe();
  ASSERT_TRUE(rf.solved) << rf.describe();
  EXPECT_LT((ra.plan.state(req.k) - req.anchor).lpNorm<Eigen::Infinity>(), 1e-9 * (1 + req.anchor.lpNorm<Eigen::Infinity>()));
  EXPECT_LT((rb.plan.state(req.k) - req.anchor).lpNorm<Eigen::Infinity>(), 1e-6 * (1 + req.anchor.lpNorm<Eigen::Infinity>()));
  EXPECT_LT((ra.plan.z - rb.plan.z).lpNorm<Eigen::Infinity>(), 1e-3 * (1 + req.anchor.lpNorm<Eigen::Infinity>()));
  EXPECT_LT((ra.plan.v - rb.plan.v).lpNorm<Eigen::Infinity>(), 1e-3);
  EXPECT_LE(pa.violation(req, ra.plan), 1e-7);
  EXPECT_GE(pa.planCost(ra.plan), pa.planCost(rf.plan) * (1 - 1e-9));
  // the free problem's optimum moves z_0 (else the equality would not be tested)
  EXPECT_GT((rf.plan.state(req.k) - req.anchor).lpNorm<Eigen::Infinity>(), 1e-6);
  // the equality is a row of the check: a plan that starts elsewhere violates it
  EXPECT_GT(pa.violation(req, rf.plan), 1e-6);
}

TEST(Level, Theorem2WarmStartOfTheChildIsFeasible) {
  auto s = config::loadSetup(cs1(), "", {"parent-child"});
  auto& stack = *s.controllers[0].controller;
  hierarchy::Level parent = stack.level(1);
  hierarchy::Level child = stack.level(0);
  hierarchy::LevelRequest pr;
  pr.k = 0;
  pr.anchor = s.simulation.x0;
  const auto rp = parent.solve(pr);
  ASSERT_TRUE(rp.solved);
  // a Child nominal anywhere in the Parent's tube at time 0, and x in its own tube around it
  const auto E = parent.spec().tube.polytope.vertices();
  for (int j = 0; j < E.cols(); ++j) {
    hierarchy::LevelRequest cr;
    cr.k = 0;
    cr.warmStartState = rp.plan.state(0) + 0.999 * E.col(j);
    cr.anchor = cr.warmStartState;
    cr.parent = &rp.plan;
    cr.parentSpec = &parent.spec();
    const auto rc = child.solve(cr);
    EXPECT_LE(rc.warmStartViolation, 1e-7) << "vertex " << j;
    EXPECT_TRUE(rc.solved) << rc.describe();
    EXPECT_LE(child.violation(cr, rc.plan), 1e-7);
  }
}

TEST(Level, CompensatedAncillaryLawMakesTheChildErrorDynamicsLinear) {
  // case study 2's Child: u = v + K e - B^+ (g(x) - g(z)) with K = [-1, 0] around the linearisation
  // A = [0 1; 1 0], so e+ = [0 1; 0 0] e + w exactly, whatever x, z, v (the independent number)
  auto s = config::loadSetup(json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/cs2-nonlinear.json"), "",
                             {"parent-child"});
  hierarchy::Level child = s.controllers[0].controller->level(0);
  ASSERT_TRUE(child.spec().compensate);
  const Eigen::Matrix2d AK = (Eigen::Matrix2d() << 0, 1, 0, 0).finished();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ud(-1, 1);
  for (int t = 0; t < 200; ++t) {
    const VectorXd z = 4 * VectorXd::NullaryExpr(2, [&] { return ud(rng); });
    const VectorXd e = 0.2 * VectorXd::NullaryExpr(2, [&] { return ud(rng); });
    const VectorXd v = 0.1 * VectorXd::NullaryExpr(1, [&] { return ud(rng); });
    const VectorXd u = child.ancillaryInput(v, z + e, z);
    const VectorXd eNext = s.system.model->step(z + e, u) - s.system.model->step(z, v);
    EXPECT_LT((eNext - AK * e).lpNorm<Eigen::Infinity>(), 1e-12);
    EXPECT_LE(std::abs(u(0) - v(0)), std::abs(e(0)) + 1e-12);  // |u - v| = |sin x1 - sin z1| <= |e1|
  }
  // over the tube |e| <= [0.2, 0.1] the exact max of |u - v| = |sin(z1 + e1) - sin z1| is
  // 2 sin(0.1) = 0.1997 (at z1 = -0.1, e1 = 0.2): the nominal input set must leave at least that
  // margin below |u| <= 0.3 (else u can leave U), and should not waste more than 10 % of it
  const double margin = 0.3 - child.spec().V.boundingBox().second(0);
  EXPECT_GE(margin, 2 * std::sin(0.1));
  EXPECT_LE(margin, 1.1 * 2 * std::sin(0.1));
}

TEST(Level, RowScreeningGivesTheOptimumOfEveryRow) {
  // the three-level intermediate level: 121 steps x 94 corridor facets, about 12 000 rows; solved
  // by constraint generation (a working set, grown by the violated rows) and with every row
  json::Json c = json::readFile(std::string(PCMPC_SOURCE_DIR) + "/examples/three-level.json");
  c["controllers"]["three-level"]["levels"][1]["solver"] = {{"plugin", "dense-active-set"}};
  auto s = config::loadSetup(c, "", {"three-level"});
  auto& stack = *s.controllers[0].controller;
  hierarchy::Level top = stack.level(2);
  hierarchy::Level screened = stack.level(1);
  ASSERT_TRUE(screened.spec().rowScreening);
  hierarchy::LevelSpec everyRow = screened.spec();
  everyRow.rowScreening = false;
  hierarchy::Level full(everyRow);
  hierarchy::LevelRequest tr;
  tr.k = 0;
  tr.anchor = s.simulation.x0;
  const auto rp = top.solve(tr);
  ASSERT_TRUE(rp.solved) << rp.describe();
  const Eigen::MatrixXd E = top.spec().tube.polytope.vertices();
  const hierarchy::LevelSpec& sp = screened.spec();
  auto cost = [&](const hierarchy::Plan& p) {  // paper eq. (cost_fun)
    double f = 0;
    for (int i = 0; i < p.v.cols(); ++i) {
      const VectorXd e = p.z.col(i) - sp.target, u = p.v.col(i) - sp.vss;
      f += e.dot(sp.Q * e) + u.dot(sp.R * u);
    }
    const VectorXd e = p.z.col(p.v.cols()) - sp.target;
    return f + e.dot(sp.P * e);
  };
  // a sequence of solves along the parent plan (the working set of one solve seeds the next), the
  // anchor off the plan inside the parent's tube
  for (long k = 0; k <= 12; k += 3) {
    hierarchy::LevelRequest r;
    r.k = k;
    r.warmStartState = rp.plan.state(k) + 0.5 * E.col(k % E.cols());
    r.anchor = r.warmStartState;
    r.parent = &rp.plan;
    r.parentSpec = &top.spec();
    const auto a = screened.solve(r), b = full.solve(r);
    const double scale = 1.0 + b.plan.z.lpNorm<Eigen::Infinity>();
    EXPECT_LT((a.plan.z - b.plan.z).lpNorm<Eigen::Infinity>(), 1e-7 * scale) << "k=" << k;
    // the problem is badly scaled (cost ~3e10, z ~1e4, v ~1): dense-active-set with every row and
    // sparse-ipm at tolerance 1e-11 differ by up to 4e-5 in v and 3e-9 relative in the cost here
    EXPECT_LT((a.plan.v - b.plan.v).lpNorm<Eigen::Infinity>(), 1e-4 * (1.0 + b.plan.v.lpNorm<Eigen::Infinity>())) << "k=" << k;
    EXPECT_NEAR(cost(a.plan), cost(b.plan), 1e-8 * cost(b.plan)) << "k=" << k;
    EXPECT_LE(screened.violation(r, a.plan), 1e-7 * scale) << "k=" << k;  // every row, not only the working set's
  }
}

// The typed status of a solve: the solver's verdict, the same as the flags, and its message.
TEST(Level, ASolveReportsItsStatusAsAnEnum) {
  const TwoParents two = twoParents();
  hierarchy::Level parent = two.dense();
  hierarchy::LevelRequest ok;
  ok.anchor = two.sa.simulation.x0;
  const auto good = parent.solve(ok);
  EXPECT_EQ(good.status, hierarchy::LevelStatus::Solved);
  EXPECT_TRUE(good.solved);
  EXPECT_EQ(good.describe(), "optimal");
  hierarchy::LevelRequest far = ok;
  far.anchor = (VectorXd(2) << 1e7, 0).finished();  // far outside X: no plan can start there
  const auto bad = parent.solve(far);
  EXPECT_FALSE(bad.solved);
  EXPECT_EQ(bad.status, hierarchy::LevelStatus::Infeasible) << bad.describe();
  EXPECT_TRUE(bad.infeasible);
  EXPECT_EQ(bad.describe(), "infeasible");
}

// The warm start carries the rows active at the horizon's last stage to the stage that enters it:
// on case study 1's first steps (no disturbance) the Child's active set moves with the horizon, so
// steps 1-4 are optimal at their warm start (0 rows added or dropped; without the carried rows
// each needed 1: the new last stage's), with the same plan as a cold solve.
TEST(Level, TheRowsActiveAtTheLastStageWarmStartTheStageThatEntersTheHorizon) {
  auto s = config::loadSetup(cs1(), "", {"parent-child"});
  auto& stack = *s.controllers[0].controller;
  hierarchy::Level parent = stack.level(1);
  hierarchy::Level child = stack.level(0), cold = stack.level(0).replica();
  hierarchy::LevelRequest pr;
  pr.k = 0;
  pr.anchor = s.simulation.x0;
  const auto rp = parent.solve(pr);
  ASSERT_TRUE(rp.solved);
  hierarchy::Plan last;
  for (long k = 0; k < 5; ++k) {  // (at k = 5 the Child's active set changes)
    hierarchy::LevelRequest cr;
    cr.k = k;
    cr.anchor = k == 0 ? s.simulation.x0 : last.state(k);  // the nominal's own next state
    cr.warmStartState = cr.anchor;
    cr.parent = &rp.plan;
    cr.parentSpec = &parent.spec();
    cr.previous = k > 0 ? &last : nullptr;
    const auto r = child.solve(cr);
    ASSERT_TRUE(r.solved) << "k = " << k << ": " << r.describe();
    if (k > 0) {
      EXPECT_EQ(r.iterations, 0) << "k = " << k;
    }
    cold.reset();  // no warm start: the same optimum
    const auto rc = cold.solve(cr);
    ASSERT_TRUE(rc.solved);
    EXPECT_LT((rc.plan.z - r.plan.z).lpNorm<Eigen::Infinity>(), 1e-6 * (1.0 + r.plan.z.lpNorm<Eigen::Infinity>())) << "k = " << k;
    last = r.plan;
  }
}

// Set up once (DESIGN section 8): a linear level hands its solver the Hessian of every role and
// blocking phase at set-up (Level::prepare), so that case study 1's closed loops -- the stack's
// Parent, Child and secondary, and the TMPC -- factorise no Hessian in their 60 steps. The counts
// are the solver's own (QpSolver::factorizations); a prepare that did nothing would leave them at
// 0 before the loop and have the loop's first solves add them.
TEST(Level, PreparedLevelsFactoriseNoHessianInTheClosedLoop) {
  auto s = config::loadSetup(cs1(), "", {"parent-child", "tmpc"});
  ASSERT_EQ(s.controllers.size(), 2u);
  for (auto& entry : s.controllers) {
    auto& c = *entry.controller;
    std::vector<const solver::QpSolver*> solvers;
    for (int l = 0; l < c.numLevels(); ++l) solvers.push_back(c.level(l).spec().qp.get());
    if (c.secondary()) solvers.push_back(c.secondary()->spec().qp.get());
    std::vector<long> before;
    for (const auto* q : solvers) {
      ASSERT_NE(q, nullptr);
      before.push_back(q->factorizations());
      EXPECT_GT(before.back(), 0) << c.name() << ": nothing factorised at set-up";
    }
    c.reset();
    auto data = s.system.model->createData();
    VectorXd x = s.simulation.x0;
    hierarchy::StepRecord r;
    for (long k = 0; k < s.simulation.steps; ++k) {
      c.step(k, x, r);
      s.system.model->calc(*data, x, r.u);
      x = data->xnext;
    }
    for (size_t i = 0; i < solvers.size(); ++i)
      EXPECT_EQ(solvers[i]->factorizations(), before[i]) << c.name() << ", solver " << i << ": factorised in the loop";
    for (const auto& st : c.stats()) EXPECT_GT(st.solves, 0) << c.name() << ": " << st.name;
  }
}

// A warm level solves the set-up's problem with every row (its matrices built once, DESIGN
// section 8); a cold one only the rows that can be active (DESIGN section 6). Both give the same
// optimum: case study 1's Parent at its solves k = 6 .. 30 (two blocking phases, each set-up's
// problem reused, the anchor moved off the plan within the Parent's tube) and its Child at k = 1 pushed off its nominal path (the anchor moved, so that the warm start
// is not optimal), each against a cold replica.
TEST(Level, EveryRowThroughTheStagesGivesIpoptsOptimumOfTheRowsThatCanBeActive) {
  // dense-active-set keeps the matrices: each level solves its set-up's problem with every row,
  // from the first solve on, and the solver takes Ain x through the stages (StageRows). Ipopt does
  // not: it gets the rows that can be active, copied afresh -- an independent solver on an
  // independently built problem.
  json::Json b = cs1();
  for (int l = 0; l < 2; ++l)
    b["controllers"]["parent-child"]["levels"][l]["solver"] = {{"plugin", "ipopt"}, {"options", {{"tolerance", 1e-10}}}};
  auto s = config::loadSetup(cs1(), "", {"parent-child"});
  auto si = config::loadSetup(b, "", {"parent-child"});
  hierarchy::Level parent = s.controllers[0].controller->level(1), parentRef = si.controllers[0].controller->level(1);
  hierarchy::Level child = s.controllers[0].controller->level(0), childRef = si.controllers[0].controller->level(0);
  auto same = [](const hierarchy::Plan& a, const hierarchy::Plan& b) {
    return (a.z - b.z).lpNorm<Eigen::Infinity>() <= 1e-5 * (1.0 + a.z.lpNorm<Eigen::Infinity>()) &&
           (a.v - b.v).lpNorm<Eigen::Infinity>() <= 1e-5 * (1.0 + a.v.lpNorm<Eigen::Infinity>());
  };
  hierarchy::LevelRequest pr;
  pr.k = 0;
  pr.anchor = s.simulation.x0;
  const auto p0 = parent.solve(pr), p0r = parentRef.solve(pr);
  ASSERT_TRUE(p0.solved && p0r.solved) << p0.describe() << " / " << p0r.describe();
  EXPECT_EQ(p0.qpRows, 635) << "the Parent's first solve: every row of its set-up's problem";
  EXPECT_LT(p0r.qpRows, 400) << "Ipopt's: the rows that can be active";
  EXPECT_TRUE(same(p0.plan, p0r.plan));
  hierarchy::Plan last = p0.plan;
  for (long k = 6; k <= 30; k += 6) {  // blocking phases 2, 0, 2, 0, 2: each set-up's problem reused
    hierarchy::LevelRequest prk = pr;
    prk.k = k;
    prk.anchor = last.state(k) + (VectorXd(2) << 2.0 * (k % 12 == 0 ? 1 : -1), 0.5).finished();  // inside E_P
    prk.previous = &last;
    const auto pk = parent.solve(prk), pkr = parentRef.solve(prk);
    ASSERT_TRUE(pk.solved && pkr.solved) << "k = " << k;
    EXPECT_GT(pk.qpRows, pkr.qpRows) << "k = " << k;
    EXPECT_TRUE(same(pk.plan, pkr.plan)) << "k = " << k;
    last = pk.plan;
  }

  hierarchy::LevelRequest cr;
  cr.k = 0;
  cr.anchor = s.simulation.x0;
  cr.warmStartState = cr.anchor;
  cr.parent = &p0.plan;
  cr.parentSpec = &parent.spec();
  hierarchy::LevelRequest crr = cr;
  crr.parentSpec = &parentRef.spec();
  const auto c0 = child.solve(cr), c0r = childRef.solve(crr);
  ASSERT_TRUE(c0.solved && c0r.solved) << c0.describe() << " / " << c0r.describe();
  EXPECT_EQ(c0.qpRows, 426) << "cs1's Child: 12 stages of corridor, state and input rows, and the initial-state rows";
  EXPECT_TRUE(same(c0.plan, c0r.plan));
  hierarchy::LevelRequest cr1 = cr, cr1r = crr;
  cr1.k = cr1r.k = 1;
  cr1.anchor = cr1r.anchor = c0.plan.state(1) + (VectorXd(2) << 0.3, -0.6).finished();  // a disturbance within the Child's tube
  cr1.warmStartState = cr1r.warmStartState = cr1.anchor;
  cr1.previous = &c0.plan;
  cr1r.previous = &c0r.plan;
  const auto c1 = child.solve(cr1), c1r = childRef.solve(cr1r);
  ASSERT_TRUE(c1.solved && c1r.solved) << c1.describe() << " / " << c1r.describe();
  EXPECT_EQ(c1.qpRows, 426);
  EXPECT_LT(c1r.qpRows, c1.qpRows);
  EXPECT_TRUE(same(c1.plan, c1r.plan));
}

// ---------------------------------------------------------------------------------------------
// The stack's checks and phases on case study 1, against numbers built here from the sets.
namespace {
// Case study 1's bi-level stack run undisturbed from x0 for steps 0..k-1 (x+ = A x + B u).
VectorXd runUndisturbed(hierarchy::StackController& stack, const config::Setup& s, long steps) {
  VectorXd x = s.simulation.x0;
  for (long k = 0; k < steps; ++k) x = s.system.model->step(x, stack.step(k, x).u);
  return x;
}
}  // namespace

// Theorem 2's premise x_k in z_{k|k-1} (+) E_C is counted as a tube exit exactly when it fails:
// a state 1e-3 outside E_C (along a facet normal through a vertex) is one exit of that distance,
// a state just inside is none (hierarchy/stack.hpp: tolerance 1e-7 + 1e-8 |x|, 3e-5 here).
TEST(Stack, AStateJustOutsideTheChildTubeIsOneExitAndOneJustInsideIsNone) {
  auto s = config::loadSetup(cs1(), "", {"parent-child"});
  auto& stack = *s.controllers[0].controller;
  const sets::Polytope& EC = stack.level(0).spec().tube.polytope;
  const Eigen::MatrixXd V = EC.vertices();
  const VectorXd v = V.col(0);
  Eigen::Index facet = 0;  // a facet through v: the smallest slack
  (EC.h() - EC.H() * v).cwiseAbs().minCoeff(&facet);
  const VectorXd normal = EC.H().row(facet).transpose() / EC.H().row(facet).norm();
  ASSERT_LT(std::abs(normal.dot(v) - EC.h()(facet) / EC.H().row(facet).norm()), 1e-9);
  stack.step(0, s.simulation.x0);
  stack.step(1, stack.plans()[0].state(1) + 0.999 * v);
  EXPECT_EQ(stack.stats()[0].tubeViolations, 0) << "a state inside the Child tube counted as an exit";
  const VectorXd z2 = stack.plans()[0].state(2);
  stack.step(2, z2 + v + 1e-3 * normal);
  EXPECT_EQ(stack.stats()[0].tubeViolations, 1) << "a state 1e-3 outside the Child tube at |x| ~ " << z2.lpNorm<Eigen::Infinity>()
                                                 << " not counted";
  EXPECT_NEAR(stack.stats()[0].maxTubeViolation, 1e-3, 1e-8);
}

// Paper eq. (initi): a Parent's new plan starts where the Child's latest prediction z^C_{k|k-1}
// lies in {z^P_k} (+) E_P -- not the measured x_k, which lies up to E_C away from it. The measured
// state is put at each vertex of z^C_{6|5} (+) E_C at the Parent's re-solve step k = 6.
TEST(Stack, AParentsNewPlanHoldsTheChildsPredictionNotTheMeasuredStateInItsTube) {
  auto s = config::loadSetup(cs1(), "", {"parent-child"});
  auto& stack = *s.controllers[0].controller;
  const long k = stack.level(1).spec().updateEvery;
  ASSERT_EQ(k, 6);
  runUndisturbed(stack, s, k);
  const sets::Polytope& EC = stack.level(0).spec().tube.polytope;
  const sets::Polytope& EP = stack.level(1).spec().tube.polytope;
  const VectorXd zc = stack.plans()[0].state(k);  // z^C_{k|k-1}
  const Eigen::MatrixXd V = EC.vertices();
  for (Eigen::Index j = 0; j < V.cols(); ++j) {
    hierarchy::StackController c = stack;  // the same plans and step counters
    c.step(k, zc + 0.999 * V.col(j));
    const hierarchy::Plan& parent = c.plans()[1];
    ASSERT_EQ(parent.k0, k) << "the Parent re-solves at k = " << k;
    EXPECT_LE(EP.distance(zc - parent.state(k)), 1e-6 * (1 + zc.lpNorm<Eigen::Infinity>()))
        << "vertex " << j << ": z^C_{k|k-1} outside {z^P_k} (+) E_P";
    EXPECT_LE(c.stats()[0].maxWarmStartViolation, 1e-6 * (1 + zc.lpNorm<Eigen::Infinity>()))
        << "vertex " << j << ": Theorem 2's warm start of the Child is infeasible";
  }
}

// The top is dropped once the nominal of the level below enters r (+) E_top, the tube around the
// top's target r (DESIGN.md section 3; paper section "Generalization"): a Child nominal z with
// z - r in E_P but z outside E_P starts the hand-over to the secondary at the next step.
TEST(Stack, TheHandOverStartsWhenTheChildNominalEntersTheParentTubeAroundItsTarget) {
  auto s = config::loadSetup(cs1(), "", {"parent-child"});
  auto& stack = *s.controllers[0].controller;
  const hierarchy::LevelSpec& ps = stack.level(1).spec();
  const sets::Polytope& EP = ps.tube.polytope;
  ASSERT_GT(ps.target.norm(), 0.0);
  // x - r well inside E_P along +e1 (the target is [40, 0]), x itself beyond E_P's extent in e1
  const double reach = EP.support(VectorXd::Unit(2, 0));
  const VectorXd x = ps.target + (VectorXd(2) << 0.75 * reach, 0).finished();
  ASSERT_GT(x(0), reach + 12) << "x must lie outside E_P by more than the Child tube's width";
  const hierarchy::StepRecord r0 = stack.step(0, x);
  const VectorXd z = stack.plans()[0].state(0);
  ASSERT_TRUE(EP.contains(z - ps.target, 1e-9)) << "precondition: z^C_0 - r in E_P, z^C_0 = " << z.transpose();
  ASSERT_FALSE(EP.contains(z, 1e-9)) << "precondition: z^C_0 outside the untranslated E_P";
  ASSERT_EQ(stack.stats().back().solves, 0);
  stack.step(1, s.system.model->step(x, r0.u));
  EXPECT_GE(stack.stats().back().solves, 1) << "the secondary was not tried after the Child nominal entered r (+) E_P";
}
