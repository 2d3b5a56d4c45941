#!/usr/bin/env bash
# The second CI stage: clang build with AddressSanitizer + UndefinedBehaviorSanitizer (and
# libFuzzer coverage on the framework), the test suite under it (PCMPC_TEST_QUICK=1: a tenth of the
# repetitions of the longest tests), then the config fuzzer for a bounded time.
# Usage: scripts/sanitize.sh [--build-dir DIR] [--fuzz-seconds S]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir="$here/build-asan"
fuzz_seconds=60
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir=$2; shift ;;
    --fuzz-seconds) fuzz_seconds=$2; shift ;;
    *) echo "sanitize.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
"$here/scripts/setup.sh" --deps-only --also "clang libclang-rt-14-dev"  # waits for the apt lock if need be
CC=clang CXX=clang++ cmake -S "$here" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPCMPC_SANITIZE=ON -DPCMPC_FUZZ=ON \
  -DPCMPC_BUILD_BENCH=OFF >/dev/null
cmake --build "$build_dir" -j2
export LSAN_OPTIONS="suppressions=$here/tests/lsan.supp"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# The Ipopt reference solve of the badly scaled N = 60 QP takes ~4 min here and LeakSanitizer's
# tracer crashes at its exit (inside MUMPS' threads): that one test runs in the Release stage only.
# The Slurm test (label slurm) checks scripts and a cluster, not new code paths: Release stage only.
# The cart-pole example designs its tubes to a fixed point (30 s in Release, minutes under ASan):
# its end-to-end test and its replay as a fuzz seed run in the Release stage only.
(cd "$build_dir" && PCMPC_TEST_QUICK=1 ctest --output-on-failure -j2 -LE slurm \
  -E "QpSolvers.BadlyScaledCondensedMpcQpOfCaseStudy1|ExamplesE2E.ContinuousCartPoleUnderABiLevelStackWithModelErrorTubes")
# fuzzing: every regression input first, then new inputs for a bounded time
shopt -s nullglob
replay=("$here"/tests/fuzz/regressions/* "$here"/tests/fuzz/corpus/*)
for e in "$here"/examples/*.json; do [ "$(basename "$e")" = cart-pole.json ] || replay+=("$e"); done
shopt -u nullglob
"$build_dir/tests/fuzz_config" "${replay[@]}"
corpus=$(mktemp -d)
# small, fast seeds only (an example takes up to 13 s under ASan; they were replayed above)
cp "$here"/tests/fuzz/corpus/* "$corpus"/
artifacts="$build_dir/fuzz-artifacts"
mkdir -p "$artifacts"
echo "sanitize.sh: fuzzing the config loader for ${fuzz_seconds} s"
if ! (cd "$artifacts" && "$build_dir/tests/fuzz_config" -max_total_time="$fuzz_seconds" -timeout=300 -rss_limit_mb=12000 \
      -max_len=8192 -dict="$here/tests/fuzz/config.dict" -print_final_stats=1 "$corpus" 2>&1 | grep -v "^#[0-9]*.*\(NEW\|REDUCE\|pulse\)"); then
  echo "sanitize.sh: the fuzzer found a failing input in $artifacts; add it to tests/fuzz/regressions/ with a fix" >&2
  exit 1
fi
rm -rf "$corpus"
