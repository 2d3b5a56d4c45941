"""pcmpc.design: the same hierarchy as `pcmpc design`, usable at once, and its errors."""
import json

import pytest

from conftest import example, run_cli

START = {"lower": [1000, 0], "upper": [2700, 0]}


def test_design_gives_the_commands_hierarchy_and_it_runs(tmp_path):
    import pcmpc

    system = example("designed/systems/cs1.json")
    d = pcmpc.design(system, START, budget_ms=200)
    rc, out = run_cli("design", system, "--start", json.dumps(START), "--budget-ms", "200", "-o", str(tmp_path / "cli.json"))
    assert rc == 0, out
    assert d["hierarchy"] == json.load(open(tmp_path / "cli.json"))
    assert d["levels"] == 2
    assert all(c["holds"] for c in d["checks"])
    assert [l["name"] for l in d["design"]][:2] == ["parent 1 (top)", "child"]
    for x1 in (1000.0, 2700.0):  # from both ends of the region
        cfg = dict(d["hierarchy"], simulation=dict(d["hierarchy"]["simulation"], x0=[x1, 0.0]))
        r = pcmpc.load(cfg, controllers="designed").run("designed")
        assert r.summary["constraint_violation_steps"] == 0
        assert r.summary["fallbacks"] == 0
        assert sum(r.summary["tube_violations"].values()) == 0
    # from a dict, and a start region as a CSV file
    csv = tmp_path / "starts.csv"
    csv.write_text("position,velocity\n1000,0\n2700,0\n")
    d2 = pcmpc.design(json.load(open(system)), str(csv), budget_ms=200)
    assert d2["levels"] == 2
    assert "x0_region" not in d2["hierarchy"]["simulation"]


def test_design_errors_say_what_is_needed():
    import pcmpc

    with pytest.raises(pcmpc.Error, match=r"--max-levels 3"):
        pcmpc.design(example("designed/systems/cs1-wide.json"), {"lower": [20000, 0], "upper": [20000, 0]}, budget_ms=200, max_levels=2)
    with pytest.raises(pcmpc.Error, match=r"/lower: expected 2 entries"):
        pcmpc.design(example("designed/systems/cs1.json"), {"lower": [0], "upper": [1]}, budget_ms=200)
    with pytest.raises(TypeError):
        pcmpc.design(example("designed/systems/cs1.json"), 5, budget_ms=200)
