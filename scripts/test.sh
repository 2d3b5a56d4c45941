#!/usr/bin/env bash
# The whole test suite from a fresh machine: installs what is missing, builds, runs ctest; then the
# same suite under ASan + UBSan and the config fuzzer (scripts/sanitize.sh).
# Usage: scripts/test.sh [--no-sanitize]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${PCMPC_BUILD_DIR:-$here/build}
sanitize=1
if [ "${1:-}" = "--no-sanitize" ]; then sanitize=0; shift; fi
"$here/scripts/setup.sh" --build-dir "$build_dir" "$@"
(cd "$build_dir" && ctest --output-on-failure -j2)
if [ "$sanitize" -eq 1 ]; then
  echo "test.sh: second stage: the suite under AddressSanitizer + UndefinedBehaviorSanitizer, then fuzzing"
  "$here/scripts/sanitize.sh"
fi
