"""Campaigns and figures from Python, against the command, and the example script."""
import json
import os
import re
import subprocess
import sys

import pcmpc
from conftest import SOURCE, example, run_cli


def test_montecarlo_gives_the_commands_report(cs1, tmp_path):
    rc, out = run_cli("montecarlo", example("cs1-linear.json"), "--runs", "4", "--seed", "3", "-o", str(tmp_path / "cli"))
    assert rc == 0, out
    cli = json.load(open(tmp_path / "cli" / "report.json"))
    mine = pcmpc.montecarlo(cs1, runs=4, seed=3, jobs=2, directory=tmp_path / "py")
    assert mine["controllers"] == cli["controllers"]
    assert mine["identity"] == cli["identity"]
    assert pcmpc.montecarlo(cs1, runs=2, seed=3)["runs_done"] == 2  # a temporary folder


def test_plot_writes_the_commands_figures(cs1, tmp_path):
    figures = pcmpc.plot(cs1, cs1.run(), tmp_path)
    names = sorted(os.path.basename(f) for f in figures)
    assert names == ["parent_tubes.png", "reach.png", "solve_times.png", "trajectories.png", "tubes.png"]
    assert all(os.path.getsize(f) > 10000 for f in figures)


def test_the_example_script_gives_the_commands_costs(tmp_path):
    rc, out = run_cli("run", example("cs1-linear.json"), "-o", str(tmp_path))
    assert rc == 0, out
    p = subprocess.run([sys.executable, os.path.join(SOURCE, "examples", "python", "cs1.py")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    costs = dict(re.findall(r"^(\S+): closed-loop cost (\S+),", p.stdout, re.M))
    for name in ("tmpc", "parent-child"):
        cli = json.load(open(tmp_path / name / "summary.json"))["total_cost"]
        assert float(costs[name]) == cli, (name, costs[name], cli)  # exactly: the same sums in the same order
