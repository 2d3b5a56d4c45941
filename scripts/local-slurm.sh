#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for trying and testing scripts/slurm-campaign.sh:
# munged with a freshly generated key, slurmctld and slurmd started directly as daemons (no
# systemd, no cgroups), all state, logs, sockets and the configuration in one directory.
#
# Usage: scripts/local-slurm.sh start|stop|status|env [--dir DIR] [--timeout S]
#   start    write DIR/slurm.conf, start munged, slurmctld and slurmd, wait until the node is idle
#            and print the set-up time; then: export SLURM_CONF=DIR/slurm.conf (see `env`)
#   stop     cancel every job of this cluster and stop its three daemons (SIGTERM, then SIGKILL)
#   status   which daemons run, and sinfo
#   env      print the line to paste into a shell: export SLURM_CONF=DIR/slurm.conf
#   --dir DIR    state directory (default: $PCMPC_SLURM_DIR, else ${TMPDIR:-/tmp}/pcmpc-slurm-$(id -u))
#   --timeout S  seconds `start` waits for the node and `stop` for the daemons (default 60)
# Needs Debian's slurm-wlm and munge (scripts/setup.sh installs them) and root: slurmd starts the
# jobs as their users. The node is `localhost` (127.0.0.1) with the CPU count and memory that
# `slurmd -C` reports; the daemons listen on two free ports of 127.0.0.1, so the cluster does not
# clash with another one on the same machine.
set -euo pipefail

usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; }

cmd=${1:-}
[ $# -gt 0 ] && shift
dir=${PCMPC_SLURM_DIR:-${TMPDIR:-/tmp}/pcmpc-slurm-$(id -u)}
timeout_s=60
while [ $# -gt 0 ]; do
  case "$1" in
    --dir) [ $# -ge 2 ] || { echo "local-slurm.sh: --dir needs a directory" >&2; exit 2; }; dir=$2; shift ;;
    --timeout) [ $# -ge 2 ] && [[ $2 =~ ^[0-9]+$ ]] || { echo "local-slurm.sh: --timeout needs whole seconds" >&2; exit 2; }
               timeout_s=$2; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "local-slurm.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$cmd" in
  start|stop|status|env) ;;
  -h|--help|help) usage; exit 0 ;;
  "") echo "local-slurm.sh: name a command: start, stop, status or env (see --help)" >&2; exit 2 ;;
  *) echo "local-slurm.sh: unknown command '$cmd' (start, stop, status, env)" >&2; exit 2 ;;
esac
mkdir -p "$dir" 2>/dev/null || true
dir=$(cd "$dir" 2>/dev/null && pwd || echo "$dir")
conf=$dir/slurm.conf
export SLURM_CONF=$conf

say() { echo "local-slurm.sh: $*"; }
die() { echo "local-slurm.sh: $*" >&2; exit 1; }

# pid from a pid file if that process is alive, else nothing
alive_pid() {
  local f=$1 pid
  [ -s "$f" ] || return 1
  pid=$(tr -dc '0-9' <"$f")
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && echo "$pid"
}

daemons=(slurmd slurmctld munged)
pidfile() { echo "$dir/run/$1.pid"; }

# stops the daemons by their pid files, all at once: SIGTERM, then SIGKILL after the timeout
stop_daemons() {
  local d pid waited=0 names=() pids=()
  for d in "$@"; do
    if pid=$(alive_pid "$(pidfile "$d")"); then
      kill -TERM "$pid" 2>/dev/null || true
      names+=("$d") pids+=("$pid")
    fi
  done
  local i left
  while :; do
    left=0
    for i in "${!pids[@]}"; do kill -0 "${pids[$i]}" 2>/dev/null && left=1; done
    [ "$left" -eq 1 ] || break
    if [ "$waited" -ge $((timeout_s * 10)) ]; then
      for i in "${!pids[@]}"; do
        if kill -0 "${pids[$i]}" 2>/dev/null; then
          say "${names[$i]} (pid ${pids[$i]}) did not stop after ${timeout_s}s; killing it"
          kill -KILL "${pids[$i]}" 2>/dev/null || true
        fi
      done
      break
    fi
    sleep 0.1
    waited=$((waited + 1))
  done
  for i in "${!pids[@]}"; do say "stopped ${names[$i]} (pid ${pids[$i]})"; done
  for d in "$@"; do rm -f "$(pidfile "$d")"; done
}

do_stop() {
  if [ -f "$conf" ] && alive_pid "$(pidfile slurmctld)" >/dev/null; then
    # the jobs first, so that no job step outlives its slurmd
    timeout 10 scancel --quiet --user="$(id -un)" 2>/dev/null || true
    local waited=0
    while [ "$waited" -lt $((timeout_s * 2)) ] && [ -n "$(timeout 5 squeue --noheader --format=%i 2>/dev/null)" ]; do
      sleep 0.5
      waited=$((waited + 1))
    done
  fi
  stop_daemons "${daemons[@]}"
}

do_status() {
  local d pid rc=0
  for d in munged slurmctld slurmd; do
    if pid=$(alive_pid "$(pidfile "$d")"); then say "$d: running (pid $pid)"; else say "$d: not running"; rc=1; fi
  done
  if [ "$rc" -eq 0 ]; then
    timeout 10 sinfo --Node --long || rc=1
  fi
  return "$rc"
}

# two free TCP ports on 127.0.0.1 (the kernel's choice; released again before slurm binds them)
free_ports() {
  python3 - <<'PY'
import socket
socks = [socket.socket() for _ in range(2)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(" ".join(str(s.getsockname()[1]) for s in socks))
for s in socks:
    s.close()
PY
}

do_start() {
  local t0 missing=() tool
  t0=$(date +%s.%N)
  for tool in munged mungekey slurmctld slurmd sbatch sinfo scontrol python3; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
  done
  [ ${#missing[@]} -eq 0 ] || die "not found: ${missing[*]}; install Debian's slurm-wlm and munge (scripts/setup.sh does)"
  [ "$(id -u)" -eq 0 ] || die "needs root (slurmd starts the jobs as their users)"
  local d
  for d in "${daemons[@]}"; do
    if pid=$(alive_pid "$(pidfile "$d")"); then
      die "$d of this cluster already runs (pid $pid; state in $dir); run 'scripts/local-slurm.sh stop --dir $dir' first"
    fi
  done
  rm -rf "$dir/munge" "$dir/state" "$dir/spool" "$dir/run" "$dir/log"
  mkdir -p "$dir/munge" "$dir/state" "$dir/spool/slurmd-localhost" "$dir/run" "$dir/log"
  chmod 700 "$dir" "$dir/munge"

  # munge: a key of our own and a socket of our own, so a system munged (if any) is not involved
  mungekey --create --keyfile="$dir/munge/munge.key" --bits=1024 >/dev/null
  chmod 400 "$dir/munge/munge.key"
  local sock=$dir/munge/munge.socket
  munged --key-file="$dir/munge/munge.key" --socket="$sock" --pid-file="$(pidfile munged)" \
    --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" --force \
    || die "munged did not start; see $dir/log/munged.log"

  local ports ctl_port node_port user node cpus
  read -r ctl_port node_port <<<"$(free_ports)"
  user=$(id -un)
  # `slurmd -C` reports this machine's CPUs, sockets, cores, threads and memory (in MB)
  node=$(slurmd -C | head -n 1)
  node=${node#NodeName=* }
  cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node")
  cat >"$conf" <<EOF
# written by scripts/local-slurm.sh: a single-node cluster on 127.0.0.1, state in $dir
ClusterName=pcmpc-local
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctl_port
SlurmdPort=$node_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/slurmd-localhost
SlurmctldPidFile=$(pidfile slurmctld)
SlurmdPidFile=$(pidfile slurmd)
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# no cgroups: processes are tracked through /proc, tasks are not confined
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdParameters=config_overrides
MailProg=/bin/true
MessageTimeout=30
MinJobAge=300
KillWait=5
InactiveLimit=0
NodeName=localhost NodeAddr=127.0.0.1 $node State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  slurmctld -f "$conf" -c -i || die "slurmctld did not start; see $dir/log/slurmctld.log"
  slurmd -f "$conf" -N localhost || die "slurmd did not start; see $dir/log/slurmd.log"

  # up when the node is idle (it may say "unknown" or "down" for a few seconds first)
  local waited=0 state=""
  while :; do
    state=$(timeout 5 sinfo --noheader --Node --format=%T 2>/dev/null | head -n 1 || true)
    [ "$state" = "idle" ] && break
    if [ "$waited" -ge $((timeout_s * 5)) ]; then
      echo "local-slurm.sh: the node is not idle after ${timeout_s}s (state '${state}'); logs in $dir/log:" >&2
      tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 2>/dev/null || true
      do_stop >&2
      exit 1
    fi
    sleep 0.2
    waited=$((waited + 1))
  done
  local t1
  t1=$(date +%s.%N)
  say "up: node localhost ($cpus CPUs), partition 'local', controller on 127.0.0.1:$ctl_port, state in $dir"
  say "set-up time $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }') s"
  say "use it with: export SLURM_CONF=$conf"
}

case "$cmd" in
  start) do_start ;;
  stop) do_stop ;;
  status) do_status ;;
  env) echo "export SLURM_CONF=$conf" ;;
esac
