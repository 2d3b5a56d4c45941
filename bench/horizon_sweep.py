#!/usr/bin/python3
"""Parent solve time against the Parent horizon N^P, dense active-set vs sparse-ipm vs "auto", on case study 1.

Usage: bench/horizon_sweep.py PCMPC [--horizons 60,120,...] [-o results.json] [--plot sweep.png]
Writes one variant of examples/cs1-linear.json per horizon and solver, runs `pcmpc bench` on its
parent-child controller (one closed-loop run) and prints the Parent's median and p99 solve times
and their ratios. Timings on a shared machine are noisy: compare the ratios of one run.
"""
import argparse, json, os, re, subprocess, sys, tempfile

here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("pcmpc")
ap.add_argument("--horizons", default="60,120,240,480,960")
ap.add_argument("--solvers", default="dense-active-set,sparse-ipm,auto")
ap.add_argument("-o", "--output")
ap.add_argument("--plot", help="also draw median and p99 against N^P (log-log) into this PNG")
a = ap.parse_args()
base = json.load(open(os.path.join(here, "..", "examples", "cs1-linear.json")))
rows = []
with tempfile.TemporaryDirectory() as tmp:
    for n in [int(x) for x in a.horizons.split(",")]:
        row = {"horizon": n}
        for solver in a.solvers.split(","):
            cfg = json.loads(json.dumps(base))
            pc = cfg["controllers"]["parent-child"]
            pc["levels"][0]["horizon"] = n
            pc["levels"][0]["solver"] = {"plugin": solver}
            cfg["controllers"] = {"parent-child": pc}
            path = os.path.join(tmp, f"cs1-{n}-{solver}.json")
            json.dump(cfg, open(path, "w"))
            out = subprocess.run([a.pcmpc, "bench", path, "--repeat", "1", "--no-progress"], capture_output=True, text=True)
            if out.returncode != 0:
                sys.exit(f"pcmpc bench failed for N={n} {solver}:\n{out.stderr}")
            # the level's row of `pcmpc bench`: median p95 p99 mean max (ms), solves, iterations median, p95
            m = re.search(r"parent-child/parent 1\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+(\d+)\s+(\d+)", out.stdout)
            if not m:
                sys.exit(f"pcmpc bench printed no row for the Parent (N={n} {solver}):\n{out.stdout}")
            row[solver] = {"median_ms": float(m.group(1)), "p99_ms": float(m.group(3)), "mean_ms": float(m.group(4)),
                           "max_ms": float(m.group(5)), "iterations_median": int(m.group(7))}
        rows.append(row)
        print(f"N^P = {n:4d}  " + "  ".join(f"{s}: median {row[s]['median_ms']:8.3f} ms p99 {row[s]['p99_ms']:8.3f} ms it {row[s]['iterations_median']:4d}"
                                            for s in a.solvers.split(",")), flush=True)
solvers = a.solvers.split(",")
first = next(r for r in rows if r["horizon"] == 120) if any(r["horizon"] == 120 for r in rows) else rows[0]
for s in solvers:
    print(f"{s}: time at N^P = {rows[-1]['horizon']} / time at N^P = {first['horizon']}: "
          f"{rows[-1][s]['median_ms'] / first[s]['median_ms']:.1f}x")
if a.output:
    json.dump(rows, open(a.output, "w"), indent=1)
if a.plot:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    hs = [r["horizon"] for r in rows]
    for s, c in zip(solvers, ["tab:blue", "tab:orange", "tab:green", "tab:red"]):
        ax.loglog(hs, [r[s]["median_ms"] for r in rows], "o-", color=c, label=f"{s} median")
        ax.loglog(hs, [r[s]["p99_ms"] for r in rows], "x:", color=c, label=f"{s} p99")
    anchor = next((s for s in solvers if "sparse" in s), solvers[0])
    ref = rows[0][anchor]["median_ms"]
    ax.loglog(hs, [ref * h / hs[0] for h in hs], "k--", lw=0.8, label=f"linear in N^P (from {anchor})")
    ax.set_xlabel("Parent horizon N^P (case study 1, blocking 4)")
    ax.set_ylabel("Parent solve time [ms]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.plot, dpi=110)
    print(f"plot: {a.plot}")
