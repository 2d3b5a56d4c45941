#!/usr/bin/python3
"""Instructions per level (valgrind callgrind): where a controller's closed-loop steps spend them.

Usage: bench/instructions_by_level.py [CONFIG] [CONTROLLER ...] [--build DIR] [--mean-ratio R --median-ratio R]

For each controller, two `pcmpc run`s under callgrind (instruction counts do not depend on the
machine's load):
  1. everything inside StackController::step, one dump per step (as bench/instructions.sh, which
     gives the same totals);
  2. every Level::solve (build, warm start, QP/NLP solve, checks of one level), one dump per solve.
The run's trajectory.csv says which levels solved at each step (their ms columns), in the order
the stack solves them (the secondary's hand-over attempt first, then the levels from the top
down), so each solve's dump is given to its level. "rest of the step" is what the step spends
outside the levels' solves (the tube checks, the hand-over test, the records).

With two controllers and --mean-ratio / --median-ratio, it prints the budget the second one would
have to meet to be that many times faster than the first (total and median step), next to what
its levels spend: the arithmetic behind issue 14's ratio targets.
Default: examples/cs1-linear.json tmpc parent-child. Needs valgrind and a built tree.
"""
import argparse, csv, glob, os, statistics, subprocess, sys, tempfile

here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("config", nargs="?", default=os.path.join(here, "..", "examples", "cs1-linear.json"))
ap.add_argument("controllers", nargs="*")
ap.add_argument("--build", default=os.environ.get("PCMPC_BUILD_DIR", os.path.join(here, "..", "build")))
ap.add_argument("--mean-ratio", type=float, default=5.0)
ap.add_argument("--median-ratio", type=float, default=7.5)
a = ap.parse_args()
controllers = a.controllers or ["tmpc", "parent-child"]
pcmpc = os.path.join(a.build, "framework", "pcmpc")
STEP = "pcmpc::hierarchy::StackController::step(long, Eigen::Matrix<double, -1, 1, 0, -1, 1> const&, pcmpc::hierarchy::StepRecord&)"
SOLVE = "pcmpc::hierarchy::Level::solve(pcmpc::hierarchy::LevelRequest const&, pcmpc::hierarchy::LevelResult&)"


def dumps(fn, tag, controller, tmp):
    """One dump per call of fn: their instruction counts in call order, and the run's folder."""
    prefix = os.path.join(tmp, f"{controller}-{tag}")
    run = prefix + "-run"
    cmd = ["valgrind", "--tool=callgrind", "--collect-atstart=no", f"--toggle-collect={fn}", f"--dump-after={fn}",
           f"--callgrind-out-file={prefix}.%p", pcmpc, "run", a.config, "--controller", controller, "-o", run]
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"instructions_by_level.py: {' '.join(cmd[-6:])} failed:\n{p.stderr[-2000:]}")
    files = [f for f in glob.glob(prefix + ".*.*")]
    files.sort(key=lambda f: int(f.rsplit(".", 1)[1]))
    counts = []
    for f in files:
        with open(f) as fh:
            for line in fh:
                if line.startswith("summary:"):
                    counts.append(int(line.split()[1]))
                    break
    traj = glob.glob(os.path.join(run, "**", "trajectory.csv"), recursive=True)
    if not traj:
        sys.exit(f"instructions_by_level.py: no trajectory.csv in {run}")
    return counts, traj[0]


def solve_order(traj):
    """Per step, the levels that solved, in the stack's order: secondary, then top-down, then the Child."""
    with open(traj) as fh:
        rows = list(csv.DictReader(fh))
    levels = [c[3:-1] for c in rows[0].keys() if c.startswith("ms[")]
    secondary = [l for l in levels if l.endswith("/secondary")]
    others = [l for l in levels if l not in secondary]  # child first, then parent 1, 2, ...
    order = secondary + others[::-1]
    return [[l for l in order if float(r[f"ms[{l}]"]) > 0.0] for r in rows], levels


if not os.path.exists(pcmpc):
    sys.exit(f"instructions_by_level.py: no {pcmpc} (build first, or --build DIR)")
results = {}
with tempfile.TemporaryDirectory() as tmp:
    for c in controllers:
        steps, _ = dumps(STEP, "step", c, tmp)
        solves, traj = dumps(SOLVE, "solve", c, tmp)
        order, levels = solve_order(traj)
        expected = sum(len(o) for o in order)
        if len(steps) != len(order) or len(solves) != expected:
            sys.exit(f"instructions_by_level.py: {c}: {len(steps)} step dumps for {len(order)} steps, "
                     f"{len(solves)} solve dumps for {expected} solves in {traj}")
        per = {l: [] for l in levels}
        it = iter(solves)
        for o in order:
            for l in o:
                per[l].append(next(it))
        results[c] = (steps, per)
        total = sum(steps)
        print(f"{c}: {len(steps)} steps, {total} instructions ({total // len(steps)} per step; "
              f"median step {int(statistics.median(steps))}, first step {steps[0]})")
        print(f"  {'level':34s} {'solves':>6s} {'instructions':>13s} {'share':>6s} {'first':>10s} {'median':>10s} {'max':>10s}")
        for l in levels:
            v = per[l]
            if not v:
                continue
            print(f"  {l:34s} {len(v):6d} {sum(v):13d} {100 * sum(v) / total:5.1f}% {v[0]:10d} "
                  f"{int(statistics.median(v)):10d} {max(v):10d}")
        rest = total - sum(solves)
        print(f"  {'rest of the step':34s} {len(steps):6d} {rest:13d} {100 * rest / total:5.1f}%")
if len(controllers) == 2:
    base, other = controllers
    bt, ot = sum(results[base][0]), sum(results[other][0])
    bm, om = statistics.median(results[base][0]), statistics.median(results[other][0])
    print(f"{other} vs {base}: {bt / ot:.2f}x fewer instructions per step on the mean, {bm / om:.2f}x on the median step")
    print(f"  {a.mean_ratio:g}x on the mean: {other} may spend {int(bt / a.mean_ratio)} instructions in the run "
          f"({int(bt / a.mean_ratio / len(results[other][0]))} per step); it spends {ot}")
    for l, v in results[other][1].items():
        if v:
            print(f"    of which {l}: {sum(v)} ({len(v)} solves)")
    print(f"  {a.median_ratio:g}x on the median: its median step may cost {int(bm / a.median_ratio)}; it costs {int(om)}")
