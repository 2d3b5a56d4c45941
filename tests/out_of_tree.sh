#!/usr/bin/env bash
# Installs pcmpc into a temporary prefix, builds examples/custom-model-plugin against the installed
# package only, and runs its hierarchy with the plugin found through PCMPC_PLUGIN_PATH.
set -euo pipefail
src=$1
build=$2
extra_flags=${3:-}  # the sanitizer build passes its flags: plugins must share the host's
cxx=${4:-c++}      # and its compiler (clang's and gcc's ASan runtimes do not mix)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
# every installed header compiles on its own against the installed headers only (the SDK is
# closed: nothing it includes was left out), and nothing internal was installed
eigen=$(pkg-config --cflags eigen3)
for h in $(cd "$work/prefix/include/pcmpc" && find . -name '*.hpp' | sort); do
  echo "#include \"${h#./}\"" | "$cxx" -std=c++17 -fsyntax-only $eigen -I"$work/prefix/include/pcmpc" -x c++ - ||
    { echo "installed header ${h#./} does not compile alone against the install" >&2; exit 1; }
done
for internal in cli/command.hpp io/report_json.hpp control/condensing.hpp util/progress.hpp; do
  if [ -e "$work/prefix/include/pcmpc/$internal" ]; then echo "internal header $internal was installed" >&2; exit 1; fi
done
cmake -S "$src/examples/custom-model-plugin" -B "$work/plugin" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS="$extra_flags" >/dev/null
cmake --build "$work/plugin" -j2 >/dev/null
test -f "$work/plugin/plugins/pcmpc-model-pendulum.so"
listing=$(PCMPC_PLUGIN_PATH="$work/plugin/plugins" "$work/prefix/bin/pcmpc" plugins)
grep -q "pendulum" <<<"$listing"
# a wrong option of the out-of-tree plugin: exit 1 and the option's pointer, not a crash
set +e
bad=$(PCMPC_PLUGIN_PATH="$work/plugin/plugins" "$work/prefix/bin/pcmpc" check-model pendulum --options '{"dt": [0.1]}' 2>&1)
rc=$?
set -e
if [ "$rc" -ne 1 ] || ! grep -q "/options/dt: expected number, got array" <<<"$bad"; then
  echo "bad pendulum options: exit $rc, output: $bad" >&2
  exit 1
fi
PCMPC_PLUGIN_PATH="$work/plugin/plugins" "$work/prefix/bin/pcmpc" run "$src/examples/custom-model-plugin/hierarchy.json" \
  -o "$work/out" --no-progress
python3 - "$work/out/tmpc/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["complete"] and s["converged"], s
assert s["max_constraint_violation"] == 0.0, s
print("out-of-tree plugin run: converged, cost %.3f" % s["total_cost"])
PY
# the installed command finds the installed plugins, not the build tree's
listing=$("$work/prefix/bin/pcmpc" plugins)
grep -q "$work/prefix/lib/pcmpc/plugins" <<<"$listing"
if grep -q "$build/plugins" <<<"$listing"; then echo "the installed pcmpc searches the build tree" >&2; exit 1; fi
grep -q "sqp" <<<"$listing"
echo "installed package: plugins found under the prefix only"
# the installed Python package (cmake --install puts it under the prefix): it loads the installed
# library, not the build tree's, and runs a hierarchy with the out-of-tree plugin
py=$(ls -d "$work"/prefix/lib/python3.*/dist-packages 2>/dev/null | head -n 1 || true)  # none when built without Python (sanitizers)
if [ -n "$py" ]; then
  PYTHONPATH="$py" PCMPC_PLUGIN_PATH="$work/plugin/plugins" /usr/bin/python3 - "$src" "$work/prefix" <<'PY'
import os, sys
import pcmpc
prefix = sys.argv[2]
assert pcmpc.__file__.startswith(prefix), pcmpc.__file__
libs = [l.split()[-1] for l in open("/proc/self/maps") if "libpcmpc.so" in l]
assert libs and all(l.startswith(prefix) for l in libs), libs
h = pcmpc.load(os.path.join(sys.argv[1], "examples", "custom-model-plugin", "hierarchy.json"))
r = h.run(h.names[0])
assert r.complete and r.summary["max_constraint_violation"] == 0.0, r.summary
print("installed Python package: %s from the prefix, cost %.3f" % (h.names[0], r.summary["total_cost"]))
PY
fi
