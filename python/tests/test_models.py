"""Models from Python: plugins evaluated, and Python functions as the model of a hierarchy."""
import copy
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import pcmpc
from conftest import SOURCE, example


def sine(x, u):
    return np.array([x[1], math.sin(x[0]) + u[0]])


def sine_jacobian(x, u):
    return np.array([[0.0, 1.0], [math.cos(x[0]), 0.0]]), np.array([[0.0], [1.0]])


STRUCTURE = dict(A=np.array([[0.0, 1.0], [0.46, 0.0]]), B=np.array([[0.0], [1.0]]))


def test_a_plugin_model_is_evaluated_from_python():
    m = pcmpc.model("cs2-sine", {"a": 2.0})
    assert (m.nx, m.nu) == (2, 1)
    x, u = np.array([0.7, -0.2]), np.array([0.1])
    assert np.allclose(m.step(x, u), [-0.2, 2 * math.sin(0.7) + 0.1], rtol=0, atol=1e-15)
    Fx, Fu = m.linearize(x, u)
    assert np.allclose(Fx, [[0, 1], [2 * math.cos(0.7), 0]], atol=1e-15) and np.allclose(Fu, [[0], [1]])
    with pytest.raises(pcmpc.ConfigError) as e:
        pcmpc.model("cs2-sine", {"nope": 1})
    assert e.value.pointer.startswith("/options")
    with pytest.raises(pcmpc.Error, match="not found; searched"):
        pcmpc.model("no-such-model")


def test_a_python_function_is_a_model_with_its_jacobian_or_finite_differences():
    pcmpc.register_model("t-sine", sine, nx=2, nu=1, jacobian=sine_jacobian)
    pcmpc.register_model("t-sine-fd", sine, nx=2, nu=1)
    a, b = pcmpc.model("t-sine"), pcmpc.model("t-sine-fd")
    assert a.jacobian_kind == "analytic" and b.jacobian_kind != "analytic"
    x, u = np.array([1.1, 0.3]), np.array([-0.2])
    assert np.array_equal(a.step(x, u), sine(x, u))
    (Ax, Au), (Bx, Bu) = a.linearize(x, u), b.linearize(x, u)
    assert np.allclose(Ax, Bx, atol=1e-6) and np.allclose(Au, Bu, atol=1e-6)
    assert pcmpc.unregister_model("t-sine-fd") and not pcmpc.unregister_model("t-sine-fd")
    with pytest.raises(pcmpc.Error, match="registered in this process: .*t-sine"):  # a misspelt name: what there is
        pcmpc.model("t-sin")


def test_a_faulty_python_model_is_an_error_naming_it():
    pcmpc.register_model("t-raises", lambda x, u: 1 / 0, nx=2, nu=1)
    with pytest.raises(pcmpc.Error, match="t-raises: the Python f raised ZeroDivisionError"):
        pcmpc.model("t-raises").step(np.zeros(2), np.zeros(1))
    pcmpc.register_model("t-shape", lambda x, u: np.zeros(3), nx=2, nu=1)
    with pytest.raises(pcmpc.Error, match=r"t-shape: f\(x, u\) is 3 x 1, expected 2 x 1"):
        pcmpc.model("t-shape").step(np.zeros(2), np.zeros(1))
    with pytest.raises(pcmpc.Error, match="takes x of 2 and u of 1 entries"):
        pcmpc.model("t-shape").step(np.zeros(3), np.zeros(1))


def test_a_python_model_under_the_bi_level_stack_gives_the_plugins_numbers():
    pcmpc.register_model("t-py-sine", sine, nx=2, nu=1, jacobian=sine_jacobian, **STRUCTURE)
    cfg = json.load(open(example("cs2-nonlinear.json")))
    mine = copy.deepcopy(cfg)
    mine["system"]["model"] = {"plugin": "t-py-sine"}
    for name in ("parent-child", "tmpc-robust"):
        py = pcmpc.load(mine, controllers=[name]).run(name)
        cpp = pcmpc.load(cfg, controllers=[name]).run(name)
        assert py.complete and py.summary["constraint_violation_steps"] == 0
        assert py.summary["total_cost"] == pytest.approx(cpp.summary["total_cost"], rel=1e-12), name
        assert np.allclose(py.x, cpp.x, rtol=0, atol=1e-12)


def test_the_custom_model_example_runs():
    p = subprocess.run([sys.executable, os.path.join(SOURCE, "examples", "python", "custom_model.py")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    line = [l for l in p.stdout.splitlines() if l.startswith("parent-child:")][0]
    costs = [float(v.rstrip(",")) for v in line.split() if v[0].isdigit() and "." in v][:2]
    assert costs[0] == costs[1], line


def test_a_python_model_cannot_take_a_plugins_name_nor_options():
    with pytest.raises(ValueError, match="'linear' is the model plugin .*pcmpc-model-linear.so"):
        pcmpc.register_model("linear", sine, nx=2, nu=1)
    pcmpc.register_model("t-opts", sine, nx=2, nu=1, jacobian=sine_jacobian, **STRUCTURE)
    cfg = json.load(open(example("cs2-nonlinear.json")))
    cfg["system"]["model"] = {"plugin": "t-opts", "options": {"a": 1}}
    with pytest.raises(pcmpc.ConfigError, match="the Python model 't-opts' takes no options") as e:
        pcmpc.load(cfg, controllers=["parent-child"])
    assert e.value.pointer == "/system/model/options"
