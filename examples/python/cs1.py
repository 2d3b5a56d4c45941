#!/usr/bin/python3
"""Case study 1 from Python: the Parent-Child stack and the conventional tube MPC of
examples/cs1-linear.json, stepped in our own loop on the plant x+ = A x + B u + w.
Prints the same closed-loop costs as `pcmpc run examples/cs1-linear.json`."""
import os

import numpy as np

import pcmpc

here = os.path.dirname(os.path.abspath(__file__))
h = pcmpc.load(os.path.join(here, "..", "cs1-linear.json"))
A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])  # the double integrator (paper's B)
Q, R = np.diag([1.0, 1.0]), np.array([[1.0]])                       # the file's cost
w = h.disturbance()                                                 # the file's disturbance, n x steps
for name, c in h.controllers.items():
    c.reset()
    x, cost = h.x0.copy(), 0.0
    for k in range(h.steps):
        u = np.clip(c.step(x), -5.0, 5.0)                           # the actuator's saturation, |u| <= 5
        cost += x @ Q @ x + u @ R @ u
        x = A @ x + B @ u + w[:, k]
    print(f"{name}: closed-loop cost {cost!r}, final state {x}")
