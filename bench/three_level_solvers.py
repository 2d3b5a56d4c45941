#!/usr/bin/python3
"""The three-level example's intermediate Parent (121 steps, a 94-facet corridor, ~12 000 rows) on
three QP formulations, measured in one `pcmpc bench` run:
  every-row   dense-active-set on the condensed QP with every row (row_screening off)
  screening   the default "auto": dense-active-set with constraint generation (row_screening)
  sparse-ipm  the Riccati interior-point method on the uncondensed stage QP

Usage: bench/three_level_solvers.py PCMPC [--repeat R]
Prints pcmpc bench's table (per level median / p95 / p99 and iterations; "(per iteration)" is the
closed-loop step) for the three controllers; compare the rows of one run (the machine is noisy).
"""
import argparse, json, os, subprocess, sys, tempfile

here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("pcmpc")
ap.add_argument("--repeat", type=int, default=3)
a = ap.parse_args()
base = json.load(open(os.path.join(here, "..", "examples", "three-level.json")))
tl = base["controllers"]["three-level"]
variants = {"every-row": ({"plugin": "dense-active-set"}, False), "screening": ({"plugin": "auto"}, True),
            "sparse-ipm": ({"plugin": "sparse-ipm"}, True)}
base["controllers"] = {}
for name, (solver, screening) in variants.items():
    c = json.loads(json.dumps(tl))
    c["levels"][1]["solver"] = solver
    c["levels"][1]["row_screening"] = screening
    base["controllers"][name] = c
with tempfile.TemporaryDirectory() as tmp:
    path = os.path.join(tmp, "three-level-solvers.json")
    json.dump(base, open(path, "w"))
    out = subprocess.run([a.pcmpc, "bench", path, "--repeat", str(a.repeat), "--no-progress"], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"pcmpc bench failed:\n{out.stderr}")
    print(out.stdout)
