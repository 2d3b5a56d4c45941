#!/usr/bin/env bash
# Installs the Debian 12 packages pcmpc needs (only those missing), then configures and builds.
# Usage: scripts/setup.sh [--deps-only] [--build-dir DIR] [--sanitize] [--targets "T..."] [--also "PKG..."]
#   --targets "T..."  build only these CMake targets (e.g. pcmpc-runtime: the command and every
#                     plugin, what scripts/main-job.sh needs); default: everything (tests, benchmarks)
#   --also "PKG..."   further Debian packages to install (scripts/sanitize.sh: clang)
# apt and dpkg allow one package manager at a time: when another one holds the lock (an install
# in another shell, unattended-upgrades), this waits for it, up to 10 minutes, saying so.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir="$here/build"
deps_only=0
sanitize=OFF
targets=""
also=""
while [ $# -gt 0 ]; do
  case "$1" in
    --deps-only) deps_only=1 ;;
    --build-dir) build_dir=$2; shift ;;
    --sanitize) sanitize=ON ;;
    --targets) targets=$2; shift ;;
    --also) also=$2; shift ;;
    *) echo "setup.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

lock_timeout=600  # seconds

# Pid of a process holding one of the apt/dpkg locks, or nothing (POSIX locks in /proc/locks).
apt_lock_holder() {
  local f ino
  for f in /var/lib/dpkg/lock-frontend /var/lib/dpkg/lock /var/lib/apt/lists/lock /var/cache/apt/archives/lock; do
    [ -e "$f" ] || continue
    ino=$(stat -c %i "$f")
    awk -v ino="$ino" '$2 != "->" { n = split($6, d, ":"); if (d[n] == ino) { print $5; exit } }' /proc/locks 2>/dev/null
  done | head -n 1
}

# Waits until no package manager holds the locks, printing a line when it starts and every minute.
wait_for_apt() {
  local waited=0 pid
  while pid=$(apt_lock_holder) && [ -n "$pid" ]; do
    if [ $((waited % 60)) -eq 0 ]; then
      echo "setup.sh: waiting for the apt/dpkg lock, held by pid $pid ($(ps -o comm= -p "$pid" 2>/dev/null || echo '?')), ${waited}s of at most ${lock_timeout}s"
    fi
    if [ "$waited" -ge "$lock_timeout" ]; then
      echo "setup.sh: the apt/dpkg lock is still held after ${lock_timeout}s; run this again once pid $pid has finished" >&2
      exit 1
    fi
    sleep 5
    waited=$((waited + 5))
  done
}

# apt-get that waits for the lock itself too (the lock may be taken between the check and the call).
apt_get() {
  wait_for_apt
  $sudo_cmd apt-get -o DPkg::Lock::Timeout=$lock_timeout "$@"
}

packages=(build-essential cmake pkg-config git
  libeigen3-dev coinor-libipopt-dev libsundials-dev libspdlog-dev nlohmann-json3-dev
  libboost-dev libboost-filesystem-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcdd-dev libglpk-dev python3-matplotlib
  python3-dev pybind11-dev python3-numpy python3-pytest  # the Python module (docs/python.md)
  slurm-wlm munge)  # a local single-node Slurm for the test of scripts/slurm-campaign.sh
read -r -a extra <<<"$also"
missing=()
for p in "${packages[@]}" "${extra[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup.sh: installing missing Debian packages: ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  export DEBIAN_FRONTEND=noninteractive
  apt_get update -qq
  apt_get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "setup.sh: all Debian packages present"
fi
[ "$deps_only" -eq 1 ] && exit 0

cmake -S "$here" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DPCMPC_SANITIZE=$sanitize >/dev/null
if [ -n "$targets" ]; then
  read -r -a target_list <<<"$targets"
  cmake --build "$build_dir" -j2 --target "${target_list[@]}"
else
  cmake --build "$build_dir" -j2
fi
# Debian's /usr/bin/python3 imports the build tree's package (docs/python.md; `cmake --install`
# installs it instead, with the library, into <prefix>/lib/python3.X/dist-packages)
if [ "$sanitize" = OFF ] && [ -d "$build_dir/python/pcmpc" ] && [ -x /usr/bin/python3 ]; then
  site=$(/usr/bin/python3 -c 'import sysconfig; print(sysconfig.get_path("purelib"))')
  if mkdir -p "$site" 2>/dev/null && echo "$(cd "$build_dir" && pwd)/python" > "$site/pcmpc-build.pth" 2>/dev/null; then
    echo "setup.sh: /usr/bin/python3 imports pcmpc from $build_dir/python ($site/pcmpc-build.pth)"
  else
    echo "setup.sh: cannot write $site/pcmpc-build.pth; use PYTHONPATH=$build_dir/python" >&2
  fi
fi
