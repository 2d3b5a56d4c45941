#!/usr/bin/env bash
# The 10 000-run Monte Carlo campaigns of docs/results.md ("Monte Carlo: 10 000 runs"): the stacks of
# the linear examples, seed 2026, one record per run in OUT/<example>-<controller>/runs.jsonl.
# Campaigns resume: run the same command again after an interruption and only the missing runs are
# done. Hours of CPU on a 2-core machine; CI runs 200-run slices (test_montecarlo).
# Usage: scripts/campaigns-10k.sh [--out DIR] [--jobs J] [--runs N] [EXAMPLE:CONTROLLER ...]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
out="$here/out/campaigns-10k"
jobs=2
runs=10000
pcmpc="${PCMPC:-$here/build/framework/pcmpc}"
list=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift ;;
    --jobs) jobs=$2; shift ;;
    --runs) runs=$2; shift ;;
    -h|--help) sed -n 2,6p "$0"; exit 0 ;;
    *:*) list+=("$1") ;;
    *) echo "campaigns-10k.sh: unknown argument '$1' (EXAMPLE:CONTROLLER, --out, --jobs, --runs)" >&2; exit 2 ;;
  esac
  shift
done
[ ${#list[@]} -gt 0 ] || list=(triple-integrator:three-level point-mass-2d:parent-child cs1-linear:parent-child
                               quadrotor-planar:parent-child three-level:three-level)
[ -x "$pcmpc" ] || { echo "campaigns-10k.sh: $pcmpc not built (scripts/setup.sh)" >&2; exit 1; }
mkdir -p "$out"
for ec in "${list[@]}"; do
  e=${ec%%:*}; c=${ec##*:}
  echo "campaigns-10k.sh: $e / $c, $runs runs"
  "$pcmpc" montecarlo "$here/examples/$e.json" --controller "$c" --runs "$runs" --seed 2026 --jobs "$jobs" -o "$out/$e-$c"
done
