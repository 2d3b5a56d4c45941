#!/usr/bin/env bash
# Instructions per closed-loop step (valgrind callgrind): one `pcmpc run` per controller, counting
# only what runs inside StackController::step (into a StepRecord: every level's build, solve and checks; the plant
# simulation and the set-up excluded), divided by the run's steps.
# Usage: bench/instructions.sh [CONFIG] [CONTROLLER...]   (default: examples/cs1-linear.json tmpc parent-child)
# Needs valgrind (Debian package valgrind) and a built tree (PCMPC_BUILD_DIR, default build/).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${PCMPC_BUILD_DIR:-$here/build}
cfg=${1:-$here/examples/cs1-linear.json}
shift || true
controllers=("$@")
[ ${#controllers[@]} -gt 0 ] || controllers=(tmpc parent-child)
command -v valgrind >/dev/null || { echo "instructions.sh: valgrind is not installed (apt-get install valgrind)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-28s %8s %16s %14s\n' controller steps instructions per_step
for c in "${controllers[@]}"; do
  valgrind --tool=callgrind --callgrind-out-file="$tmp/$c.out" --toggle-collect='pcmpc::hierarchy::StackController::step(long, Eigen::Matrix<double, -1, 1, 0, -1, 1> const&, pcmpc::hierarchy::StepRecord&)' \
    "$build/framework/pcmpc" run "$cfg" --controller "$c" -o "$tmp/run-$c" >/dev/null 2>"$tmp/$c.log" ||
    { cat "$tmp/$c.log" >&2; exit 1; }
  ir=$(sed -n 's/^summary: //p' "$tmp/$c.out" | awk '{print $1}')
  steps=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['steps'])" "$tmp/run-$c/$c/summary.json" 2>/dev/null ||
          /usr/bin/python3 -c "import json,glob,sys; print(json.load(open(glob.glob(sys.argv[1]+'/**/summary.json', recursive=True)[0]))['steps'])" "$tmp/run-$c")
  printf '%-28s %8d %16d %14d\n' "$c" "$steps" "$ir" "$((ir / steps))"
done
