#!/usr/bin/python3
"""Figures of a pcmpc run folder (pcmpc run CONFIG -o DIR; then pcmpc plot DIR).

Writes DIR/plots/{tubes,reach,trajectories,parent_tubes,solve_times}.png, the counterparts of the
paper's Figs. tubes, reach, tra/cost, init/sim and of the timing claims.
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols = {}
    for key in rows[0].keys() if rows else []:
        vals = []
        for r in rows:
            try:
                vals.append(float(r[key]))
            except ValueError:
                vals.append(r[key])
        cols[key] = vals
    return cols


def polygon(ax, verts, offset=(0.0, 0.0), **kw):
    if not verts:
        return
    xs = [v[0] + offset[0] for v in verts] + [verts[0][0] + offset[0]]
    ys = [v[1] + offset[1] for v in verts] + [verts[0][1] + offset[1]]
    ax.plot(xs, ys, **kw)


def main(run_dir):
    sets = json.load(open(os.path.join(run_dir, "sets.json")))
    ctrls = sets["controllers"]
    names = [n for n in ctrls if os.path.exists(os.path.join(run_dir, n, "trajectory.csv"))]
    traj = {n: read_csv(os.path.join(run_dir, n, "trajectory.csv")) for n in names}
    summ = {n: json.load(open(os.path.join(run_dir, n, "summary.json"))) for n in names}
    out = os.path.join(run_dir, "plots")
    os.makedirs(out, exist_ok=True)
    two_d = all(len(ctrls[n]["levels"][0]["target"]) == 2 for n in ctrls)

    if two_d:
        # Fig. tubes: every level's tube cross section, one panel per level kind
        levels = []
        for n in ctrls:
            for lv in ctrls[n]["levels"]:
                if lv["name"] not in [l["name"] for l in levels]:
                    levels.append(lv)
        fig, axes = plt.subplots(1, len(levels), figsize=(4.2 * len(levels), 4), squeeze=False)
        for ax, lv in zip(axes[0], levels):
            polygon(ax, lv["tube_vertices"], color="tab:blue", lw=2)
            ax.fill([v[0] for v in lv["tube_vertices"]], [v[1] for v in lv["tube_vertices"]], alpha=0.2)
            ax.set_title(f"tube E of {lv['name']}\n({lv['tube'].get('designer')}, {lv['tube'].get('facets')} facets)", fontsize=9)
            ax.set_xlabel("e1 (position error)")
            ax.set_ylabel("e2 (velocity error)")
            ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "tubes.png"), dpi=120)
        plt.close(fig)

        # Fig. reach: controllable sets
        fig, ax = plt.subplots(figsize=(7, 5))
        i = 0
        for n, c in ctrls.items():
            if c.get("controllable_set_vertices"):
                polygon(ax, c["controllable_set_vertices"], color=COLORS[i % 6], lw=2, label=f"{n}: feasible initial states")
                i += 1
            if c.get("child_controllable_set_vertices"):
                polygon(ax, c["child_controllable_set_vertices"], color=COLORS[i % 6], lw=1.5, ls="--",
                        label=f"{n}: Child's N-step controllable set")
                i += 1
            if c["type"] == "stack":
                top = c["levels"][0]
                polygon(ax, top["tube_vertices"], offset=top["target"], color="k", lw=1, label=f"{n}: r (+) E of the top Parent")
        x0 = sets["x0"]
        ax.plot([x0[0]], [x0[1]], "k*", ms=12, label="x0")
        ax.set_xlabel("x1 (position)")
        ax.set_ylabel("x2 (velocity)")
        ax.set_title("Controllable sets (paper Fig. reach)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "reach.png"), dpi=120)
        plt.close(fig)

    # Figs. tra / cost: states, input, cumulative cost
    nx = len([k for k in next(iter(traj.values())).keys() if k.startswith("x")]) if traj else 0
    nu = len([k for k in next(iter(traj.values())).keys() if k.startswith("u")]) if traj else 0
    panels = nx + nu + 1
    fig, axes = plt.subplots(panels, 1, figsize=(8, 2.3 * panels), sharex=True)
    for i, n in enumerate(names):
        t = traj[n]
        k = t["k"]
        for j in range(nx):
            axes[j].plot(k, t[f"x{j + 1}"], color=COLORS[i % 6], label=n)
            axes[j].set_ylabel(f"x{j + 1}")
        for j in range(nu):
            axes[nx + j].step(k, t[f"u{j + 1}"], where="post", color=COLORS[i % 6], label=n)
            axes[nx + j].set_ylabel(f"u{j + 1}")
        axes[-1].plot(k, t["cumulative_cost"], color=COLORS[i % 6], label=f"{n} (total {summ[n]['total_cost']:.4g})")
        for s in summ[n]["phase_switch_steps"]:
            for ax in axes:
                ax.axvline(s, color=COLORS[i % 6], ls=":", lw=1)
    axes[-1].set_ylabel("cumulative cost")
    axes[-1].set_xlabel("time step k")
    if traj and max(max(traj[n]["cumulative_cost"]) for n in names) > 1e4:
        axes[-1].set_yscale("log")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title("States, input and cumulative cost (dotted: a Parent becomes inactive)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "trajectories.png"), dpi=120)
    plt.close(fig)

    # Fig. init: Parent tubes along the run with the Child's nominal inside
    stacks = [n for n in names if ctrls[n]["type"] == "stack"]
    if two_d and stacks:
        fig, axes = plt.subplots(1, len(stacks), figsize=(7 * len(stacks), 5), squeeze=False)
        for ax, n in zip(axes[0], stacks):
            t = traj[n]
            parents = ctrls[n]["levels"][:-1]
            for p_i, lv in enumerate(reversed(parents)):
                key = f"p{p_i + 1}_z"
                if f"{key}1" not in t:
                    continue
                first = True
                for a, b in zip(t[f"{key}1"], t[f"{key}2"]):
                    if isinstance(a, float) and not math.isnan(a):
                        polygon(ax, lv["tube_vertices"], offset=(a, b), color=COLORS[(p_i + 2) % 6], lw=0.6, alpha=0.6,
                                label=f"{lv['name']} tube {{z^P_k}} (+) E" if first else None)
                        first = False
            ax.plot(t["z1"], t["z2"], "o-", color="tab:blue", ms=3, lw=1, label="Child nominal z^C_k")
            ax.plot(t["x1"], t["x2"], "-", color="k", lw=0.8, label="actual state x_k")
            ax.set_xlabel("x1 (position)")
            ax.set_ylabel("x2 (velocity)")
            ax.set_title(f"{n}: Parent tubes and the Child's nominal trajectory (paper Fig. init)", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "parent_tubes.png"), dpi=120)
        plt.close(fig)

    # solve times per level and iteration
    fig, ax = plt.subplots(figsize=(8, 4))
    i = 0
    for n in names:
        t = traj[n]
        for key in t:
            if key.startswith("ms[") and any(v > 0 for v in t[key]):
                ks = [kk for kk, v in zip(t["k"], t[key]) if v > 0]
                vs = [v for v in t[key] if v > 0]
                ax.semilogy(ks, vs, ".", color=COLORS[i % 6], label=key[3:-1])
                i += 1
    ax.set_xlabel("time step k")
    ax.set_ylabel("solve time [ms]")
    ax.set_title("Solve time per level and iteration")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "solve_times.png"), dpi=120)
    plt.close(fig)
    print(f"plots in {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: plot.py RUN_DIR")
    main(sys.argv[1])
