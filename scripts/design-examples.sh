#!/usr/bin/env bash
# The designed hierarchies of examples/designed/ (docs/design.md, docs/results.md "pcmpc design"):
# for each case, `pcmpc design` on its system file and start region (its report in
# examples/designed/<case>.txt), `pcmpc validate`, a Monte Carlo campaign from points of the start
# region (200 runs by default), and the closed-loop cost against the hand-written example at that
# example's x0. Prints one table row per case.
#   scripts/design-examples.sh [--runs N] [--only CASE] [--build-dir DIR] [--out DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir=$here/build
runs=200
only=""
out=$here/out/designed
while [ $# -gt 0 ]; do
  case $1 in
    --runs) runs=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --build-dir) build_dir=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
pcmpc=$build_dir/framework/pcmpc
cd "$here"  # the reports name the files relative to the repository
sys=examples/designed/systems
dst=examples/designed
mkdir -p "$out"
# case | system | start region | budget ms | max levels | hand-written file | its controller
cases=(
  "cs1-one-level|cs1|{\"lower\": [-20, -2], \"upper\": [100, 2]}|2|4||"
  "cs1-two-level|cs1|{\"lower\": [1000, 0], \"upper\": [2700, 0]}|2|4|cs1-linear.json|parent-child"
  "cs1-three-level|cs1-wide|{\"lower\": [15000, 0], \"upper\": [20000, 0]}|5|4|three-level.json|three-level"
  "cs2|cs2-nonlinear|{\"lower\": [3.9, 3.9], \"upper\": [4.1887902047863905, 4.1887902047863905]}|5|4|cs2-nonlinear.json|parent-child"
  "triple-integrator|triple-integrator|{\"lower\": [800, 0, 0], \"upper\": [1000, 0, 0]}|5|4|triple-integrator.json|three-level"
  "point-mass-2d|point-mass-2d|{\"lower\": [30, 20, 0, 0], \"upper\": [40, 25, 0, 0]}|5|4|point-mass-2d.json|parent-child"
  "quadrotor-planar|quadrotor-planar|{\"lower\": [30, 0, 0, 0, 0, 0], \"upper\": [40, 0, 0, 0, 0, 0]}|5|4|quadrotor-planar.json|parent-child"
)
printf "%-18s %6s %9s %17s %7s %7s %9s %9s %7s %6s %13s %13s %8s\n" case levels design_s p99_design/bench budget runs viol_runs tube_runs failed fallb cost_designed cost_hand ratio
for c in "${cases[@]}"; do
  IFS='|' read -r name system start budget levels hand handctl <<<"$c"
  [ -n "$only" ] && [ "$only" != "$name" ] && continue
  "$pcmpc" design "$sys/$system.json" --start "$start" --budget-ms "$budget" --max-levels "$levels" -o "$dst/$name.json" >"$dst/$name.txt"
  "$pcmpc" validate "$dst/$name.json" >/dev/null
  rm -rf "$out/$name-mc"
  "$pcmpc" montecarlo "$dst/$name.json" --runs "$runs" --jobs 2 --no-progress -o "$out/$name-mc" >"$out/$name-mc.txt"
  bench_p99=$("$pcmpc" bench "$dst/$name.json" --controller designed --repeat 3 --no-progress 2>/dev/null | awk '$1 == "designed" && $2 == "(per" {print $6}')
  cost_d=""; cost_h=""; ratio=""
  if [ -n "$hand" ]; then
    # the designed file from the hand-written example's x0, steps and disturbance
    /usr/bin/python3 - "$dst/$name.json" "$here/examples/$hand" "$out/$name-at-x0.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); h = json.load(open(sys.argv[2]))
for k in ("x0", "steps", "disturbance"):
    if k in h["simulation"]: d["simulation"][k] = h["simulation"][k]
d["simulation"].pop("x0_region", None)
json.dump(d, open(sys.argv[3], "w"), indent=1)
PY
    "$pcmpc" run "$out/$name-at-x0.json" --controller designed -o "$out/$name-at-x0" --no-progress >/dev/null
    "$pcmpc" run "$here/examples/$hand" --controller "$handctl" -o "$out/$name-hand" --no-progress >/dev/null
    cost_d=$(/usr/bin/python3 -c "import json;print('%.6g'%json.load(open('$out/$name-at-x0/designed/summary.json'))['total_cost'])")
    cost_h=$(/usr/bin/python3 -c "import json;print('%.6g'%json.load(open('$out/$name-hand/$handctl/summary.json'))['total_cost'])")
    ratio=$(/usr/bin/python3 -c "print('%.3f'%($cost_d/$cost_h))")
  fi
  row=$(/usr/bin/python3 - "$dst/$name.txt" "$out/$name-mc/report.json" "$bench_p99" <<'PY'
import json, re, sys
txt = open(sys.argv[1]).read()
levels = re.search(r": (\d+) levels?", txt).group(1)
secs = re.search(r"designed in ([0-9.]+) s", txt).group(1)
p99 = [l.split() for l in txt.splitlines() if l.startswith("designed ")][-1][6]
rep = json.load(open(sys.argv[2]))["controllers"]["designed"]
print(levels, secs, p99 + "/" + sys.argv[3], rep["complete_runs"], rep["runs_with_constraint_violations"], rep["runs_with_tube_violations"], rep["failed_runs"], rep["fallbacks"])
PY
)
  read -r lv secs p99 n viol tube failed fallb <<<"$row"
  printf "%-18s %6s %9s %17s %7s %7s %9s %9s %7s %6s %13s %13s %8s\n" "$name" "$lv" "$secs" "$p99" "$budget" "$n" "$viol" "$tube" "$failed" "$fallb" "$cost_d" "$cost_h" "$ratio"
done
