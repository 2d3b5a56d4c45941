"""pcmpc.load, controllers stepped from Python, runs and their summaries, against the command."""
import copy
import json
import os

import numpy as np
import pytest

import pcmpc
from conftest import CLI, example, run_cli

TIMING = {"solve_time_ms", "step_latency_ms", "max_wait_ms"}


def without_timing(j):
    if isinstance(j, dict):
        return {k: without_timing(v) for k, v in j.items() if k not in TIMING}
    if isinstance(j, list):
        return [without_timing(v) for v in j]
    return j


def test_a_file_and_its_dict_give_the_same_controllers(cs1):
    cfg = json.load(open(example("cs1-linear.json")))
    h = pcmpc.load(cfg)
    assert h.names == cs1.names and sorted(h.names) == ["parent-child", "tmpc"]
    assert np.array_equal(h.x0, [2700, 0])
    assert h.steps == 60
    a, b = h.run("parent-child"), cs1.run("parent-child")
    assert a.summary["total_cost"] == b.summary["total_cost"]


def test_a_bad_dict_raises_config_error_with_its_pointer():
    cfg = json.load(open(example("cs1-linear.json")))
    bad = copy.deepcopy(cfg)
    bad["controllers"]["tmpc"]["horizon"] = 0
    with pytest.raises(pcmpc.ConfigError) as e:
        pcmpc.load(bad)
    assert e.value.pointer == "/controllers/tmpc/horizon"
    assert "/controllers/tmpc/horizon" in str(e.value)
    bad = copy.deepcopy(cfg)
    bad["system"]["input_bounds"]["lower"] = [-5, 0]
    with pytest.raises(pcmpc.ConfigError) as e:
        pcmpc.load(bad)
    assert e.value.pointer == "/system/input_bounds/lower"
    with pytest.raises(TypeError):
        pcmpc.load(42)


def test_the_summary_is_the_commands_summary_json(cs1, tmp_path):
    rc, out = run_cli("run", example("cs1-linear.json"), "-o", str(tmp_path))
    assert rc == 0, out
    for name, r in cs1.run().items():
        assert r.complete and r.error == ""
        cli = json.load(open(tmp_path / name / "summary.json"))
        assert without_timing(r.summary) == without_timing(cli)
        # the arrays are the run's: x has steps + 1 columns, u and z steps, stage costs sum to the total
        assert r.x.shape == (2, 61) and r.u.shape == (1, 60) and r.z.shape == (2, 60)
        assert r.stage_cost.sum() == pytest.approx(r.summary["total_cost"], rel=1e-12)
        assert len(r.phases) == 60


def test_stepping_in_a_python_loop_gives_the_runs_trajectory(cs1):
    A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
    w = cs1.disturbance()
    for name, c in cs1.controllers.items():
        ref = cs1.run(name)
        c.reset()
        x = cs1.x0.copy()
        for k in range(cs1.steps):
            u = np.clip(c.step(x), -5, 5)
            assert c.record["k"] == k
            assert np.array_equal(u, ref.u[:, k])
            assert c.record["phase"] == ref.phases[k]
            x = A @ x + B @ u + w[:, k]
        assert np.allclose(x, ref.x[:, -1], rtol=0, atol=1e-9 * np.abs(x).max())
        assert len(c.plans) == len(c.sets()["levels"])  # one plan per level of the stack (the secondary's aside)


def test_a_step_with_a_wrong_state_size_is_an_error(cs1):
    c = cs1.controllers["tmpc"]
    with pytest.raises(pcmpc.Error, match="x has 3 entries, the system has 2 states"):
        c.step(np.zeros(3))


def test_a_run_on_a_given_disturbance(cs1):
    zero = np.zeros((2, 60))
    r = cs1.run("tmpc", zero)
    assert r.complete
    with pytest.raises(pcmpc.Error, match="the disturbance has 3 rows"):
        cs1.run("tmpc", np.zeros((3, 60)))
    with pytest.raises(KeyError):
        cs1.run("nobody")


def test_x0_outside_a_feasible_region_is_a_start_up_warning():
    h = pcmpc.load(example("three-level.json"))
    assert any("x0 = [20000, 0] is outside the feasible region of parent-child" in w for w in h.warnings), h.warnings
    # outside the region of every controller: an error, as for the command
    with pytest.raises(pcmpc.ConfigError, match="lies outside the feasible region of every controller") as e:
        pcmpc.load(example("three-level.json"), controllers="parent-child")  # a name alone is one controller
    assert e.value.pointer == "/simulation/x0"
    assert isinstance(e.value, pcmpc.Error)


def test_a_dict_may_hold_numpy_values_and_a_nan_is_named_by_its_pointer():
    cfg = json.load(open(example("cs1-linear.json")))
    cfg["simulation"]["x0"] = np.array([2700.0, 0.0])
    cfg["simulation"]["steps"] = np.int64(60)
    cfg["system"]["input_bounds"] = {"lower": np.array([-5.0]), "upper": np.array([5.0])}
    assert pcmpc.load(cfg, controllers=["tmpc"]).run("tmpc").complete
    cfg["system"]["input_bounds"]["upper"] = np.array([float("nan")])
    with pytest.raises(pcmpc.ConfigError) as e:
        pcmpc.load(cfg)
    assert e.value.pointer == "/system/input_bounds/upper/0"
    assert isinstance(e.value, pcmpc.Error) and isinstance(e.value, ValueError)  # one except catches every pcmpc error


def test_an_x0_outside_the_state_bounds_names_the_entry():
    cfg = json.load(open(example("cs1-linear.json")))
    cfg["simulation"]["x0"] = [2700, -20000]
    with pytest.raises(pcmpc.ConfigError, match=r"entry 1 \(velocity\) is -20000, outside \[-10000, 10000\]") as e:
        pcmpc.load(cfg)
    assert e.value.pointer == "/simulation/x0"


def test_a_given_disturbance_must_be_two_dimensional(cs1):
    with pytest.raises(pcmpc.Error, match="2-D array"):
        cs1.run("tmpc", np.zeros(2))
    assert cs1.run("tmpc", np.zeros((2, 7))).summary["steps"] == 7  # as many steps as columns


def _shared_file(tmp_path):
    """Case study 1's TMPC in a file whose plugin_paths name a folder beside it holding a library
    named as the installed double-integrator that is no plugin: its static initialiser writes the
    file $PCMPC_TEST_UNTRUSTED_MARKER (tests/plugins/not_a_plugin.cpp)."""
    import shutil

    lib = "pcmpc-model-double-integrator.so"
    build = os.path.dirname(os.path.dirname(os.path.abspath(CLI)))
    (tmp_path / "plugins").mkdir()
    shutil.copy(os.path.join(build, "test-plugins-untrusted", lib), tmp_path / "plugins" / lib)
    cfg = json.load(open(example("cs1-linear.json")))
    cfg["controllers"] = {"tmpc": cfg["controllers"]["tmpc"]}
    cfg.pop("reference", None)
    cfg["simulation"]["steps"] = 5
    cfg["plugin_paths"] = ["plugins"]
    path = tmp_path / "shared.json"
    path.write_text(json.dumps(cfg))
    return str(path), tmp_path / "marker"


def test_a_files_plugin_paths_are_ignored_unless_allowed(tmp_path, monkeypatch):
    path, marker = _shared_file(tmp_path)
    monkeypatch.setenv("PCMPC_TEST_UNTRUSTED_MARKER", str(marker))
    monkeypatch.delenv("PCMPC_ALLOW_FILE_PLUGIN_PATHS", raising=False)
    h = pcmpc.load(path)
    assert not marker.exists(), "the library beside the file was loaded"
    assert any(w.startswith("/plugin_paths: ignored") for w in h.warnings), h.warnings
    # the run's summary records the installed plugins it loaded, with their SHA-256
    plugins = h.run("tmpc").summary["plugins"]
    assert {(p["family"], p["name"]) for p in plugins} >= {("model", "double-integrator")}, plugins
    for p in plugins:
        assert p["path"].endswith(os.path.join("plugins", "pcmpc-" + {"model": "model", "qp_solver": "qp", "nlp_solver": "nlp",
                                                                     "tube_designer": "tube"}[p["family"]] + "-" + p["name"] + ".so"))
        assert len(p["sha256"]) == 64 and p["version"]
    # allowed: the folder is searched first, its library is loaded and is no plugin
    with pytest.raises(pcmpc.ConfigError) as e:
        pcmpc.load(path, allow_file_plugin_paths=True)
    assert e.value.pointer == "/system/model/plugin"
    assert "not a pcmpc plugin" in str(e.value)
    assert marker.exists()
