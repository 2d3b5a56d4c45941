#!/usr/bin/env bash
# The second CI stage: clang build with AddressSanitizer + UndefinedBehaviorSanitizer (and
# libFuzzer coverage on the framework), the test suite under it (PCMPC_TEST_QUICK=1: a tenth of the
# repetitions of the longest tests), then the two fuzz targets (docs/robustness.md): every input of
# tests/fuzz/regressions/ and the seeds replayed through both, then fuzz_validate (the checks without
# the sets, fast) and fuzz_config (the whole loader with its sets, slow) for a bounded time each.
# Usage: scripts/sanitize.sh [--build-dir DIR] [--fuzz-seconds S] [--fuzz-config-seconds S] [--fuzz-only]
#   --fuzz-seconds S         fuzz_validate's budget (default 45)
#   --fuzz-config-seconds S  fuzz_config's budget (default 15)
#   --fuzz-only              build the fuzz targets only and skip the test suite (long fuzzing runs)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir="$here/build-asan"
fuzz_seconds=45
fuzz_config_seconds=15
fuzz_only=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir=$2; shift ;;
    --fuzz-seconds) fuzz_seconds=$2; shift ;;
    --fuzz-config-seconds) fuzz_config_seconds=$2; shift ;;
    --fuzz-only) fuzz_only=1 ;;
    *) echo "sanitize.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
"$here/scripts/setup.sh" --deps-only --also "clang libclang-rt-14-dev"  # waits for the apt lock if need be
CC=clang CXX=clang++ cmake -S "$here" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPCMPC_SANITIZE=ON -DPCMPC_FUZZ=ON \
  -DPCMPC_BUILD_BENCH=OFF >/dev/null
if [ "$fuzz_only" -eq 1 ]; then
  cmake --build "$build_dir" -j2 --target fuzz_validate fuzz_config
else
  cmake --build "$build_dir" -j2
  export LSAN_OPTIONS="suppressions=$here/tests/lsan.supp"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # The Ipopt reference solve of the badly scaled N = 60 QP takes ~4 min here and LeakSanitizer's
  # tracer crashes at its exit (inside MUMPS' threads): that one test runs in the Release stage only.
  # The Slurm test (label slurm) checks scripts and a cluster, not new code paths: Release stage only.
  # The cart-pole example designs its tubes to a fixed point (10-30 s in Release, minutes under
  # ASan): its end-to-end test and its replay as a fuzz seed run in the Release stage only.
  # --repeat until-pass:2: LeakSanitizer's exit tracer sometimes crashes ("Tracer caught signal 11")
  # after a test that loaded Ipopt has passed (docs/robustness.md); a test that really fails, fails twice.
  (cd "$build_dir" && PCMPC_TEST_QUICK=1 ctest --output-on-failure -j2 --repeat until-pass:2 -LE slurm \
    -E "QpSolvers.BadlyScaledCondensedMpcQpOfCaseStudy1|ExamplesE2E.ContinuousCartPoleUnderABiLevelStackWithModelErrorTubes")
fi
export LSAN_OPTIONS="suppressions=$here/tests/lsan.supp"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# fuzzing: every regression input and seed through both targets first, then new inputs for a bounded time
shopt -s nullglob
replay=("$here"/tests/fuzz/regressions/* "$here"/tests/fuzz/corpus/*)
for e in "$here"/examples/*.json; do [ "$(basename "$e")" = cart-pole.json ] || replay+=("$e"); done
shopt -u nullglob
"$build_dir/tests/fuzz_validate" "${replay[@]}"
"$build_dir/tests/fuzz_config" "${replay[@]}"
artifacts="$build_dir/fuzz-artifacts"
mkdir -p "$artifacts"
# fuzz TARGET SECONDS TIMEOUT RSS_MB MAX_LEN CORPUS: libFuzzer's final statistics (exec/s) are printed
fuzz() {
  echo "sanitize.sh: fuzzing with $1 for $2 s"
  if ! (cd "$artifacts" && "$build_dir/tests/$1" -max_total_time="$2" -timeout="$3" -rss_limit_mb="$4" -max_len="$5" \
        -dict="$here/tests/fuzz/config.dict" -print_final_stats=1 "$6" 2>&1 | grep -v "^#[0-9]*.*\(NEW\|REDUCE\|pulse\)"); then
    echo "sanitize.sh: $1 found a failing input in $artifacts; add it to tests/fuzz/regressions/ with a fix" >&2
    exit 1
  fi
}
# fuzz_validate builds no set: an input over 30 s is a finding. Its seeds include the examples
# (compacted: whitespace only slows the mutations down).
corpus=$(mktemp -d)
cp "$here"/tests/fuzz/corpus/* "$corpus"/
for f in "$here"/examples/*.json; do
  python3 -c 'import json, sys; print(json.dumps(json.load(open(sys.argv[1])), separators=(",", ":")))' "$f" >"$corpus/example-$(basename "$f")"
done
fuzz fuzz_validate "$fuzz_seconds" 30 4096 12000 "$corpus"
rm -rf "$corpus"
# fuzz_config builds the sets of every input that passes the checks: small, fast seeds only (an
# example takes up to 13 s under ASan; they were replayed above)
corpus=$(mktemp -d)
cp "$here"/tests/fuzz/corpus/* "$corpus"/
fuzz fuzz_config "$fuzz_config_seconds" 300 12000 8192 "$corpus"
rm -rf "$corpus"
