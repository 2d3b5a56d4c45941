#!/usr/bin/python3
"""A model written in Python under the bi-level stack of case study 2.

The pendulum-like system of case study 2, x1+ = x2, x2+ = sin(x1) + u, written as a Python function
with its Jacobian, registered as the model "py-sine" and used by examples/cs2-nonlinear.json in
place of the C++ plugin cs2-sine (the slow path: every evaluation calls Python). The structure
x+ = A x + g(x) + B u with A = [0 1; 0.46 0] is the one cs2-sine declares (its linear_part), so the
design is the same and so are the numbers."""
import copy
import json
import math
import os

import numpy as np

import pcmpc


def f(x, u):
    return np.array([x[1], math.sin(x[0]) + u[0]])


def jacobian(x, u):
    return np.array([[0.0, 1.0], [math.cos(x[0]), 0.0]]), np.array([[0.0], [1.0]])


pcmpc.register_model("py-sine", f, nx=2, nu=1, jacobian=jacobian,
                     A=np.array([[0.0, 1.0], [0.46, 0.0]]), B=np.array([[0.0], [1.0]]))

here = os.path.dirname(os.path.abspath(__file__))
cfg = json.load(open(os.path.join(here, "..", "cs2-nonlinear.json")))
mine = copy.deepcopy(cfg)
mine["system"]["model"] = {"plugin": "py-sine"}
for name in ("parent-child",):
    py = pcmpc.load(mine, controllers=[name]).run(name)
    cpp = pcmpc.load(cfg, controllers=[name]).run(name)
    print(f"{name}: Python model cost {py.summary['total_cost']!r}, C++ plugin cost {cpp.summary['total_cost']!r}, "
          f"violations {py.summary['constraint_violation_steps']}, tube violations {sum(py.summary['tube_violations'].values())}, "
          f"step median {py.summary['solve_time_ms']['per_iteration']['median']:.3f} ms vs {cpp.summary['solve_time_ms']['per_iteration']['median']:.3f} ms")
