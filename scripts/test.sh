#!/usr/bin/env bash
# The whole test suite from a fresh machine: installs what is missing, builds, runs ctest.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${PCMPC_BUILD_DIR:-$here/build}
"$here/scripts/setup.sh" --build-dir "$build_dir" "$@"
cd "$build_dir"
ctest --output-on-failure -j2
