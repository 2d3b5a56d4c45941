"""The Python API on the systems beyond the paper: 3 states (three levels), 6 states and 2 inputs,
and a continuous-time nonlinear plant (CVODES), against the command and a loop written here."""
import json

import numpy as np
import pytest

import pcmpc
from conftest import example, run_cli
from test_hierarchy import without_timing


@pytest.mark.parametrize("name", ["triple-integrator.json", "quadrotor-planar.json"])
def test_a_python_loop_on_the_files_linear_plant_gives_the_commands_runs(name, tmp_path):
    cfg = json.load(open(example(name)))
    A, B = np.array(cfg["system"]["model"]["options"]["A"], float), np.array(cfg["system"]["model"]["options"]["B"], float)
    lo, hi = np.array(cfg["system"]["input_bounds"]["lower"], float), np.array(cfg["system"]["input_bounds"]["upper"], float)
    h = pcmpc.load(example(name))
    rc, out = run_cli("run", example(name), "-o", str(tmp_path))
    assert rc == 0, out
    w = h.disturbance()
    for cname, c in h.controllers.items():
        cli = json.load(open(tmp_path / cname / "summary.json"))
        r = h.run(cname)
        assert without_timing(r.summary) == without_timing(cli)
        assert cli["constraint_violation_steps"] == 0 and sum(cli["tube_violations"].values()) == 0
        c.reset()
        x = h.x0.copy()
        for k in range(h.steps):
            u = c.step(x)
            if np.abs(u - np.clip(u, lo, hi)).max() > 1e-9:  # the simulation's actuator: round-off is not saturated
                u = np.clip(u, lo, hi)
            assert np.array_equal(u, r.u[:, k]), (cname, k)
            x = A @ x + B @ u + w[:, k]
        assert np.allclose(x, r.x[:, -1], rtol=0, atol=1e-9 * (1 + np.abs(x).max()))


def test_the_continuous_time_cart_pole_gives_the_commands_summary(tmp_path):
    rc, out = run_cli("run", example("cart-pole.json"), "-o", str(tmp_path), "--controller", "parent-child")
    assert rc == 0, out
    h = pcmpc.load(example("cart-pole.json"), controllers="parent-child")
    r = h.run("parent-child")
    cli = json.load(open(tmp_path / "parent-child" / "summary.json"))
    assert without_timing(r.summary) == without_timing(cli)
    assert r.x.shape == (4, 101) and r.u.shape == (1, 100)
    m = pcmpc.model("cart-pole")  # the CVODES plant, evaluated from Python: one step of the run
    assert np.allclose(m.step(r.x[:, 0], r.u[:, 0]) + h.disturbance()[:, 0], r.x[:, 1], rtol=0, atol=1e-9)
