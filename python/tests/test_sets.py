"""Polytopes and the set computations from Python, against brute force and the design's own sets."""
import numpy as np
import pytest

import pcmpc
from pcmpc import Polytope

from conftest import example


def box(lo, hi):
    return Polytope.box(np.array(lo, float), np.array(hi, float))


def test_a_box_answers_like_its_inequalities():
    P = box([-1, -2], [3, 4])
    assert P.dim == 2
    assert P.contains(np.array([0.0, 0.0])) and not P.contains(np.array([3.5, 0.0]))
    assert P.support(np.array([1.0, 1.0])) == pytest.approx(7.0)
    V = P.vertices()
    assert sorted(map(tuple, np.round(V, 12))) == [(-1, -2), (-1, 4), (3, -2), (3, 4)]
    rng = np.random.default_rng(0)
    for x in rng.uniform(-5, 5, size=(200, 2)):
        assert P.contains(x) == bool(np.all(P.H @ x <= P.h + 1e-12))
    Q = Polytope.hull(V)  # the hull of its vertices (one per row) is the box again
    for d in rng.normal(size=(20, 2)):
        assert Q.support(d) == pytest.approx(P.support(d), abs=1e-9)


def test_minkowski_and_pontryagin_of_boxes_are_boxes():
    P, Q = box([-1, -2], [3, 4]), box([-0.5, -1], [0.5, 1])
    S, D = pcmpc.sets.minkowski(P, Q), pcmpc.sets.pontryagin(P, Q)
    for d in [np.array(v, float) for v in ([1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [2, -1])]:
        assert S.support(d) == pytest.approx(P.support(d) + Q.support(d), abs=1e-9)
        assert D.support(d) == pytest.approx(box([-0.5, -1], [2.5, 3]).support(d), abs=1e-9)


def test_mrpi_of_a_scalar_system_is_its_interval():
    # x+ = a x + w, |w| <= 1: the mRPI set is [-1/(1-a), 1/(1-a)], the outer approximation within epsilon
    a, eps = 0.5, 1e-4
    E = pcmpc.sets.mrpi(np.array([[a]]), box([-1], [1]), eps)
    hi = E.support(np.array([1.0]))
    assert 2.0 <= hi <= 2.0 * (1 + 10 * eps)


def test_mrpi_is_robustly_invariant_by_sampling():
    AK = np.array([[0.9, 0.2], [-0.1, 0.7]])
    W = box([-0.1, -0.1], [0.1, 0.1])
    E = pcmpc.sets.mrpi(AK, W, 1e-3)
    rng = np.random.default_rng(1)
    V = E.vertices()
    for _ in range(300):
        lam = rng.dirichlet(np.ones(len(V)))
        x = lam @ V
        w = rng.uniform(-0.1, 0.1, 2)
        assert E.contains(AK @ x + w, 1e-7)


def test_max_invariant_by_brute_force():
    AK = np.array([[1.1, 0.4], [-0.6, 0.5]])
    C = box([-1, -1], [1, 1])
    O = pcmpc.sets.max_invariant(AK, C)
    rng = np.random.default_rng(2)
    for x in rng.uniform(-1, 1, size=(400, 2)):
        stays, y = True, x.copy()
        for _ in range(200):
            if not C.contains(y, 1e-12):
                stays = False
                break
            y = AK @ y
        if abs(O.distance(x)) > 1e-6:  # away from the boundary, where round-off decides
            assert O.contains(x) == stays, x


def test_the_design_sets_are_polytopes(cs1):
    sets = cs1.sets()
    pc = sets["parent-child"]
    assert [lv["name"] for lv in pc["levels"]] == ["parent-child/parent 1", "parent-child/child"]
    child = pc["levels"][1]
    # DESIGN.md's reference: the Child tube's max |e1| is 9.1172 (mRPI outer approximation)
    assert 9.1172 <= child["tube"].support(np.array([1.0, 0.0])) <= 1.02 * 9.1172
    top = pc["levels"][0]
    assert top["terminal_set"].contains(top["target"])  # the top's terminal set holds its target
    report = cs1.sets_report()["controllers"]["parent-child"]["levels"][1]
    assert report["tube_support"]["max_abs_e"][0] == pytest.approx(child["tube"].support(np.array([1.0, 0.0])), rel=1e-9)
    # case study 1 is linear with one model at every level: each tube is certified, as sets.json says
    for lv, rl in zip(pc["levels"], cs1.sets_report()["controllers"]["parent-child"]["levels"]):
        assert lv["tube_guarantee"] == "certified" and lv["tube_guarantee_note"] == ""
        assert rl["tube"]["certificate"]["guarantee"] == "certified"


def test_a_parent_whose_disturbance_misses_the_model_gap_has_no_guarantee():
    h = pcmpc.load(example("cs2-nonlinear.json"))
    levels = h.sets()["parent-child"]["levels"]
    parent, child = levels[0], levels[1]
    assert parent["tube_guarantee"] == "none" and "does not cover" in parent["tube_guarantee_note"]
    assert child["tube_guarantee"] == "sampled" and "sampled maximum" in child["tube_guarantee_note"]


def test_the_feasible_region_holds_x0_and_the_ray_shooting_distance(cs1):
    s, rep = cs1.sets()["tmpc"], cs1.sets_report()["controllers"]["tmpc"]
    region = s["feasible_region"]
    assert region is not None and region.contains(cs1.x0)
    d = np.array(rep["ray_distance"]["direction"])
    t = rep["ray_distance"]["distance"]
    assert region.contains(0.999 * t * d, 1e-6) and not region.contains(1.01 * t * d)


def test_ray_shooting_gives_the_designs_feasible_distance(cs1):
    top = cs1.sets()["tmpc"]["levels"][0]
    rep = cs1.sets_report()["controllers"]["tmpc"]
    d = np.array(rep["ray_distance"]["direction"])
    A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
    t, feasible, capped = pcmpc.sets.ray_shoot(A, B, top["horizon"], top["state_set"], top["input_set"], top["terminal_set"],
                                               top["tube"], np.zeros(2), d, blocking=1)
    assert feasible and not capped
    assert t == pytest.approx(rep["ray_distance"]["distance"], rel=1e-6)
