#!/usr/bin/env bash
# A 4-slice Monte Carlo campaign through a real Slurm: starts a single-node Slurm on this machine
# (scripts/local-slurm.sh), submits the campaign as a job array with scripts/slurm-campaign.sh,
# lets its dependent job merge it, and checks that the merged report and records equal those of
# the same campaign run unsplit, apart from timings and the shard bookkeeping.
# Usage: tests/slurm_campaign.sh SOURCE_DIR PCMPC
# Exit 77 (ctest: skipped) when Slurm or munge is not installed or when not run as root.
set -euo pipefail
src=$1
pcmpc=$2
skip=77
missing=()
for tool in sbatch scancel sinfo slurmctld slurmd munged mungekey; do
  command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "SKIPPED: Slurm (slurm-wlm, munge) is not installed; scripts/setup.sh installs it (missing: ${missing[*]})"
  exit "$skip"
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "SKIPPED: the local Slurm needs root (slurmd starts the jobs as their users)"
  exit "$skip"
fi

config=$src/examples/cs1-linear.json
runs=8 slices=4 seed=7
work=$(mktemp -d "${TMPDIR:-/tmp}/pcmpc-slurm-test.XXXXXX")
state=$work/slurm
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  timeout 60 "$src/scripts/local-slurm.sh" stop --dir "$state" --timeout 20 || echo "slurm_campaign.sh: stopping the local Slurm failed" >&2
  if [ "$rc" -ne 0 ] && [ -d "$state/log" ]; then
    for f in "$state"/log/*.log; do echo "--- $f (last lines)" >&2; tail -n 15 "$f" >&2; done
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
# every step has a time limit; together (90 + 240 + 150 + 30 + 60 s) they stay below ctest's 600 s,
# so the local Slurm is stopped by the trap before ctest would kill this script

t_start=$(now)
timeout 90 "$src/scripts/local-slurm.sh" start --dir "$state" --timeout 60
t_up=$(now)
export SLURM_CONF=$state/slurm.conf

# the campaign as a job array of 4 slices and a dependent merge job
(cd "$work" && timeout 240 "$src/scripts/slurm-campaign.sh" "$config" --runs $runs --slices $slices --seed $seed \
   --out "$work/split" --pcmpc "$pcmpc" --wait --timeout 200)
t_split=$(now)

# the same campaign, unsplit, without Slurm
timeout 150 "$pcmpc" montecarlo "$config" --runs $runs --seed $seed --no-progress -o "$work/whole" >"$work/whole.out" 2>&1 ||
  { echo "slurm_campaign.sh: the unsplit campaign failed:" >&2; tail -n 20 "$work/whole.out" >&2; exit 1; }
t_whole=$(now)

timeout 30 python3 - "$work" "$runs" "$slices" <<'PY'
import json, re, sys
work, runs, slices = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
# timings differ between any two campaigns; throughput too
timing = re.compile(r"(^|_)(ms|timing|seconds|secs|time|throughput)(_|$)|per_second|ms_per")
# shard bookkeeping: which folder held which slice
bookkeeping = {"shard", "merged_shards", "missing_shards"}
dropped = set()

def strip(x, path=""):
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            p = path + "/" + k
            if timing.search(k) or (path == "" and k in bookkeeping) or p == "/identity/shards":  # report.json
                dropped.add(re.sub(r"/controllers/[^/]+", "/controllers/*", p))
                continue
            out[k] = strip(v, p)
        return out
    if isinstance(x, list):
        return [strip(v, path) for v in x]
    return x

def diff(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                yield f"{path}/{k}: only in {'split' if k in a else 'whole'}"
            else:
                yield from diff(a[k], b[k], f"{path}/{k}")
    elif a != b:
        yield f"{path}: split {json.dumps(a)} != whole {json.dumps(b)}"

def load(p):
    with open(p) as f:
        return json.load(f)

failures = []
split, whole = load(f"{work}/split/merged/report.json"), load(f"{work}/whole/report.json")
# the merge really combined the four slices of the array
if split.get("merged_shards") != [f"{k}/{slices}" for k in range(1, slices + 1)] or split.get("missing_shards"):
    failures.append(f"merged shards {split.get('merged_shards')}, missing {split.get('missing_shards')}")
for k in range(1, slices + 1):
    c = load(f"{work}/split/shard-{k}/campaign.json")
    if c.get("shard") != f"{k}/{slices}":
        failures.append(f"shard-{k}/campaign.json holds shard {c.get('shard')}")
    with open(f"{work}/split/slurm/slice-{k - 1}.out") as f:
        if f"slice {k}/{slices}" not in f.read():
            failures.append(f"slurm/slice-{k - 1}.out does not say it ran slice {k}/{slices}")
if not split.get("complete") or split.get("runs_done") != runs:
    failures.append(f"merged report: complete {split.get('complete')}, runs_done {split.get('runs_done')}")
failures += list(diff(strip(split), strip(whole)))

def records(p):
    with open(p) as f:
        rs = [strip(json.loads(line), "runs.jsonl:") for line in f if line.strip()]
    return sorted(rs, key=lambda r: (r["run"], r["controller"]))

rs, rw = records(f"{work}/split/merged/runs.jsonl"), records(f"{work}/whole/runs.jsonl")
controllers = whole["identity"]["controllers"]
if len(rw) != runs * len(controllers):
    failures.append(f"whole campaign: {len(rw)} records, expected {runs} x {len(controllers)}")
if len(rs) != len(rw):
    failures.append(f"{len(rs)} merged records, {len(rw)} unsplit")
for a, b in zip(rs, rw):
    failures += [f"record run {b['run']} {b['controller']}{d}" for d in diff(a, b)]

print(f"compared report.json and {len(rw)} records ({runs} runs x {len(controllers)} controllers: {', '.join(controllers)})")
print("ignored (timings, shard bookkeeping): report.json", ", ".join(sorted(dropped)))
if failures:
    print("the merged Slurm campaign differs from the unsplit one:", *failures[:40], sep="\n  ")
    sys.exit(1)
print("the merged 4-slice Slurm campaign equals the unsplit campaign")
PY
t_end=$(now)
echo "slurm_campaign.sh: times: local Slurm set-up $(secs "$t_start" "$t_up") s, 4-slice campaign through Slurm" \
  "(submit, array, merge) $(secs "$t_up" "$t_split") s, unsplit campaign $(secs "$t_split" "$t_whole") s, whole test" \
  "$(secs "$t_start" "$t_end") s before the stop"
