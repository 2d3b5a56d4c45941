#!/usr/bin/python3
"""Per-step overhead of Controller.step() from Python against the same step in C++ (case study 1).

For every step of R closed-loop runs (the plant in Python, as examples/python/cs1.py) it measures
the wall time of the Python call `c.step(x)` and the time the C++ step took inside it
(record["total_ms"], StackController::step); the difference is the binding's overhead (argument
conversion, the GIL, the returned array). Usage: PYTHONPATH=build/python bench/python_step_overhead.py [R]
"""
import statistics
import sys
import time

import numpy as np

import pcmpc

R = int(sys.argv[1]) if len(sys.argv) > 1 else 20
h = pcmpc.load(sys.argv[2] if len(sys.argv) > 2 else "examples/cs1-linear.json")
A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
w = h.disturbance()
print(f"{'controller':16} {'python call ms':>15} {'C++ step ms':>12} {'overhead us':>12}   (median; mean)")
for name, c in h.controllers.items():
    call, inner = [], []
    for _ in range(R):
        c.reset()
        x = h.x0.copy()
        for k in range(h.steps):
            t0 = time.perf_counter_ns()
            u = c.step(x)
            t1 = time.perf_counter_ns()
            call.append((t1 - t0) * 1e-6)
            inner.append(c.record["total_ms"])
            x = A @ x + B @ np.clip(u, -5, 5) + w[:, k]
    over = [a - b for a, b in zip(call, inner)]
    print(f"{name:16} {statistics.median(call):15.4f} {statistics.median(inner):12.4f} {1e3 * statistics.median(over):12.1f}"
          f"   ({statistics.mean(call):.4f}; {statistics.mean(inner):.4f}; {1e3 * statistics.mean(over):.1f})")
