#!/usr/bin/env bash
# Mutation campaign: apply each patch of tests/mutants/ in turn, rebuild, run the test suite,
# record whether the suite caught it (killed) or not (survived), revert.
#
# usage: scripts/mutants.sh BUILD_DIR [PATCH ...]
#   run from anywhere inside the repository; paths are relative to the repository root.
#   BUILD_DIR    an already configured (and built) build directory, e.g. build
#   PATCH ...    patches to run (default: every tests/mutants/*.patch)
# environment:
#   MUTANTS_DIR  folder of the patches (default tests/mutants)
#   JOBS         make/ctest parallelism (default 2)
#   CTEST_ARGS   extra ctest arguments (default: -E Slurm)
#   RESULTS      result table (default BUILD_DIR/mutants-results.tsv)
# The working tree's framework/ and plugins/ must be clean (every patch is applied to clean
# sources and reverted with git apply -R, even when the build fails or the script is interrupted).
set -u
cd "$(git rev-parse --show-toplevel)" || exit 2
build=${1:?usage: scripts/mutants.sh BUILD_DIR [PATCH ...]}
build=$(cd "$build" && pwd) || exit 2  # absolute: ctest runs inside it
shift
mdir=${MUTANTS_DIR:-tests/mutants}
jobs=${JOBS:-2}
ctest_args=${CTEST_ARGS:--E Slurm}
results=${RESULTS:-$build/mutants-results.tsv}
case $results in /*) ;; *) results=$PWD/$results ;; esac
logs=$build/mutants-logs
mkdir -p "$logs"
if [ $# -gt 0 ]; then patches=("$@"); else patches=("$mdir"/*.patch); fi
[ -e "${patches[0]}" ] || { echo "no patches in $mdir" >&2; exit 2; }
if ! git diff --quiet -- framework plugins models; then
  echo "framework/, plugins/ or models/ has local changes: commit or stash them first" >&2
  exit 2
fi

current=""
revert() {
  if [ -n "$current" ]; then
    git apply -R "$current" || echo "WARNING: could not revert $current" >&2
    current=""
  fi
}
trap 'revert; exit 130' INT TERM

# a clean build first, so that the baseline and each mutant's rebuild are incremental
echo "baseline build" >&2
if ! make -C "$build" -j"$jobs" > "$logs/baseline-build.log" 2>&1; then
  echo "the clean sources do not build (see $logs/baseline-build.log)" >&2; exit 2
fi

printf 'mutant\tresult\tseconds\tfailed_tests\n' > "$results"
killed=0 survived=0
for p in "${patches[@]}"; do
  name=$(basename "$p" .patch)
  t0=$(date +%s)
  if ! git apply "$p"; then
    printf '%s\tnot-applied\t0\t\n' "$name" >> "$results"
    echo "$name: does not apply" >&2
    continue
  fi
  current=$p
  # git apply keeps the old mtime on untouched files only; touch the patched ones so that make
  # never keeps a stale object
  git diff --name-only | xargs -r touch
  if ! make -C "$build" -j"$jobs" > "$logs/$name-build.log" 2>&1; then
    result=killed-build; failed="(build failed)"
  else
    (cd "$build" && ctest -j"$jobs" $ctest_args --output-on-failure > "$logs/$name-ctest.log" 2>&1)
    rc=$?
    failed=$(sed -n '/tests FAILED:/,$p' "$logs/$name-ctest.log" |
             sed -nE 's/^[[:space:]]*[0-9]+ - (.*) \((Failed|Timeout|SEGFAULT|Subprocess aborted|Exception|Child aborted|ILLEGAL|BAD_COMMAND|OTHER_FAULT|Not Run)[^)]*\)$/\1/p' |
             sort -u | paste -sd, -)
    if [ $rc -ne 0 ]; then result=killed; else result=survived; fi
  fi
  revert
  t1=$(date +%s)
  [ "$result" = survived ] && survived=$((survived + 1)) || killed=$((killed + 1))
  printf '%s\t%s\t%s\t%s\n' "$name" "$result" "$((t1 - t0))" "$failed" >> "$results"
  echo "$name: $result ($((t1 - t0)) s) $failed" >&2
done
# rebuild the clean sources (git apply -R rewrote them), so that the build matches the tree again
make -C "$build" -j"$jobs" > "$logs/final-build.log" 2>&1
echo "killed $killed, survived $survived (table: $results)" >&2
[ "$survived" -eq 0 ]
