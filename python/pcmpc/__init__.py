"""pcmpc: Parent-Child tube MPC hierarchies from Python (docs/python.md).

    import pcmpc
    h = pcmpc.load("examples/cs1-linear.json")
    r = h.run("parent-child")            # a closed-loop run: r.x, r.u, r.summary (= summary.json)
    c = h.controllers["parent-child"]    # or step it in your own loop:
    c.reset(); u = c.step(x)             #   c.record: phase, nominal states, solve times
"""
import math as _math
import os as _os
import tempfile as _tempfile

from . import _core  # noqa: E402
from ._core import Error  # noqa: E402


class ConfigError(Error, ValueError):
    """An error in a hierarchy at a JSON pointer: `pointer` is e.g. "/controllers/tmpc/horizon".
    A pcmpc.Error (and a ValueError)."""

    def __init__(self, pointer, message):
        super().__init__(message)
        self.pointer = pointer


from ._core import Controller, Model, Polytope, Result, model, sets, set_log_level  # noqa: E402,F401
from ._core import unregister_model  # noqa: E402,F401

__all__ = ["load", "design", "montecarlo", "plot", "set_log_level", "register_model", "unregister_model", "model", "Model", "Hierarchy", "Controller", "Result", "Polytope", "sets", "ConfigError", "Error"]


class Hierarchy:
    """A hierarchy file (or dict), validated and designed: its controllers, sets and runs."""

    def __init__(self, core, config, base):
        self._core = core
        self.config = config
        self.base = base
        #: name -> Controller, each stepped by your own loop (reset(), step(x) -> u, record)
        self.controllers = {name: core.controller(name) for name in core.names}

    @property
    def names(self):
        return list(self._core.names)

    x0 = property(lambda self: self._core.x0, doc="the file's initial state")
    steps = property(lambda self: self._core.steps, doc="the file's number of steps")
    sampling_time = property(lambda self: self._core.sampling_time)
    X = property(lambda self: self._core.X, doc="state constraint set (Polytope)")
    U = property(lambda self: self._core.U, doc="input constraint set (Polytope)")
    W = property(lambda self: self._core.W, doc="disturbance set (Polytope)")
    warnings = property(lambda self: list(self._core.warnings), doc="the design's start-up warnings")

    def disturbance(self):
        """The file's disturbance sequence (n x steps), the one every controller of run() sees."""
        return self._core.disturbance()

    def run(self, controller=None, disturbance=None):
        """Closed-loop runs as `pcmpc run`: one controller's Result, or a dict name -> Result of all.
        `disturbance` (n x steps) replaces the file's: the run then has as many steps as it has columns."""
        if disturbance is not None:
            import numpy as np

            disturbance = np.asarray(disturbance, dtype=float)
            if disturbance.ndim != 2:
                raise Error(f"run: the disturbance must be a 2-D array (n x steps), got {disturbance.ndim} dimension(s)")
        if controller is not None:
            return self._core.run(controller, disturbance)
        return {name: self._core.run(name, disturbance) for name in self.names}

    def sets(self):
        """Per controller the sets it was built with, as Polytope objects: {"levels": [{"name",
        "tube", "state_set", "input_set", "terminal_set", "K", ...}, ...] (top level first),
        "secondary": ... or None, "feasible_region": the top level's feasible region (2 states,
        linear top) or None}."""
        import numpy as np

        report = self.sets_report()["controllers"]
        out = {}
        for name, c in self.controllers.items():
            s = c.sets()
            V = report[name].get("controllable_set_vertices")
            s["feasible_region"] = Polytope.hull(np.array(V, dtype=float)) if V else None
            out[name] = s
        return out

    def sets_report(self):
        """sets.json as a dict (tubes, tightened and terminal sets, checks, feasible region)."""
        return self._core.sets_report()

    def save(self, results, directory):
        """Writes DIRECTORY/sets.json and each result's summary.json and trajectory.csv (`pcmpc run`'s files)."""
        import json

        directory = _os.fspath(directory)
        _core._ensure_directory(directory)
        _core._write_file(_os.path.join(directory, "sets.json"), json.dumps(self.sets_report(), indent=2) + "\n")
        for r in _results(results):
            r.save(directory)
        return directory


def _results(results):
    if isinstance(results, Result):
        return [results]
    if isinstance(results, dict):
        return list(results.values())
    return list(results)


def _read(config, base, who):
    """(JSON, base folder) of a file path or a dict: relative paths start at the file's folder, or
    at the current folder for a dict, unless `base` is given."""
    if isinstance(config, (str, _os.PathLike)):
        path = _os.fspath(config)
        return _core._read_file(path), base if base is not None else _os.path.dirname(path)
    if isinstance(config, dict):
        return _plain(config, ""), base if base is not None else _os.getcwd()
    raise TypeError(who + ": expected a file path or a dict, got " + type(config).__name__)


def load(config, base=None, controllers=(), allow_file_plugin_paths=False):
    """A hierarchy from a file path or a dict (the JSON of a hierarchy file), checked and designed.

    Bad input raises ConfigError with the JSON pointer of the mistake as `.pointer`. Relative paths
    in the hierarchy (disturbance files, plugin paths) are resolved against `base`: the file's
    folder, or the current folder for a dict. `controllers` restricts to the named controllers.
    The hierarchy's `plugin_paths` are searched for plugins only with `allow_file_plugin_paths=True`
    (or PCMPC_ALLOW_FILE_PLUGIN_PATHS=1): otherwise they are ignored, nothing in them is loaded,
    and `warnings` says so. Allow them only for a file you trust."""
    cfg, base = _read(config, base, "pcmpc.load")
    if isinstance(controllers, str):
        controllers = [controllers]
    return Hierarchy(_core._load(cfg, base, list(controllers), bool(allow_file_plugin_paths)), cfg, base)


def design(system, start, budget_ms, max_levels=4, base=None):
    """`pcmpc design` (docs/design.md): a hierarchy designed for a start region and a compute budget.

    `system`: a file path or a dict with a hierarchy file's "system" and "cost". `start`: a box
    {"lower": [...], "upper": [...]} or the path of a CSV file of start points. `budget_ms`: the
    budget of one closed-loop step (p99). Returns a dict: "hierarchy" (a complete hierarchy file
    with the controllers "designed" and "tmpc", for `pcmpc.load`), "levels", "design" (per level its
    choices with the reason for each), "checks" (every certificate), "timing", "notes" and
    "design_seconds". Raises pcmpc.Error, saying what would be needed, when no design covers the
    region within the budget and `max_levels`."""
    cfg, base = _read(system, base, "pcmpc.design")
    if isinstance(start, dict):
        import json as _json
        start = _json.dumps(_plain(start, "/start"))
    elif isinstance(start, _os.PathLike):
        start = _os.fspath(start)
    elif not isinstance(start, str):
        raise TypeError("pcmpc.design: start must be a box dict or a CSV path, got " + type(start).__name__)
    return _core._design(cfg, base, start, float(budget_ms), int(max_levels))


def _plain(v, pointer):
    """The JSON of a dict that may hold numpy arrays and scalars; a non-finite number or a value
    JSON cannot hold is a ConfigError at its pointer."""
    if isinstance(v, dict):
        out = {}
        for k, x in v.items():
            if not isinstance(k, str):
                raise ConfigError(pointer or "/", f"keys must be strings, got {k!r}")
            out[k] = _plain(x, pointer + "/" + k.replace("~", "~0").replace("/", "~1"))
        return out
    if hasattr(v, "tolist") and not isinstance(v, (str, bytes)):  # numpy arrays and scalars
        return _plain(v.tolist(), pointer)
    if isinstance(v, (list, tuple)):
        return [_plain(x, f"{pointer}/{i}") for i, x in enumerate(v)]
    if isinstance(v, float) and not _math.isfinite(v):
        raise ConfigError(pointer or "/", f"{v} is not a finite number")
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    raise ConfigError(pointer or "/", f"a {type(v).__name__} is not a JSON value")


def register_model(name, f, nx, nu, jacobian=None, sampling_time=1.0, A=None, B=None):
    """Makes the Python function f(x, u) -> x+ the model plugin `name` of this process (docs/python.md,
    "Models written in Python"). A name a model plugin on the search path already has is refused."""
    taken = [p for p in _core._model_plugins() if p[0] == name]
    if taken:
        raise ValueError(f"register_model: '{name}' is the model plugin {taken[0][1]}; choose another name")
    _core.register_model(name, f, nx, nu, jacobian, sampling_time, A, B)


def montecarlo(h, runs=200, seed=0, jobs=1, directory=None):
    """A Monte Carlo campaign of every controller of `h`, as `pcmpc montecarlo`: returns the report
    (report.json as a dict). Runs are written to `directory` (campaign.json, runs.jsonl,
    report.json; a temporary folder when None); a folder of the same campaign is resumed."""
    if directory is None:
        with _tempfile.TemporaryDirectory(prefix="pcmpc-montecarlo-") as d:
            return h._core.montecarlo(runs, seed, jobs, d)
    return h._core.montecarlo(runs, seed, jobs, _os.fspath(directory))


def plot(h, results, directory):
    """The figures of `pcmpc plot` (tubes, reach, trajectories, parent tubes, solve times) of
    results in memory: writes the run files to `directory`, then DIRECTORY/plots/*.png.
    Returns the paths of the figures."""
    from . import _plot

    directory = _os.fspath(directory)
    h.save(results, directory)
    _plot.main(directory)
    out = _os.path.join(directory, "plots")
    return sorted(_os.path.join(out, f) for f in _os.listdir(out) if f.endswith(".png"))
