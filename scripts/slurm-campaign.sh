#!/usr/bin/env bash
# Submits a pcmpc Monte Carlo campaign to Slurm as a job array of K slices and merges it.
#
# Usage: scripts/slurm-campaign.sh CONFIG --runs N --slices K [options] [pcmpc montecarlo options]
#   CONFIG            hierarchy file
#   --runs N          runs per controller of the whole campaign
#   --slices K        array tasks; task t (SLURM_ARRAY_TASK_ID = 0..K-1) runs --shard (t+1)/K
# options:
#   --seed S          campaign seed (default 0)
#   -o, --out DIR     campaign folder (default out/<CONFIG name>-slurm): DIR/shard-1..K, the merged
#                     report in DIR/merged/{report.json,runs.jsonl}, scripts and logs in DIR/slurm/
#   --jobs J          threads per slice, and --cpus-per-task=J (default 1)
#   --partition P     Slurm partition (default: the cluster's default)
#   --time T          time limit of each slice (sbatch --time, e.g. 01:00:00)
#   --sbatch "ARGS"   further sbatch options for both jobs (split at spaces)
#   --pcmpc PATH      the pcmpc command (default: $PCMPC, else `pcmpc` on PATH, else build/framework/pcmpc)
#   --wait            wait for the merge and print its table (default: submit and return)
#   --timeout S       with --wait: cancel both jobs and fail after S seconds (default: no limit)
#   -h, --help        this text
# Every other option is passed to each slice's `pcmpc montecarlo` (e.g. --controller NAME).
# The merge is a second job that depends on the array (--dependency=afterok:ARRAY): it runs when
# every slice has succeeded and is cancelled when one fails. CONFIG, DIR and pcmpc must be reachable
# under the same paths on the compute nodes (a shared file system). Resubmitting the same command
# resumes: finished runs of each slice are kept.
# Exit: 0 submitted (with --wait: merged), 1 a submission or a job failed, 2 bad arguments.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
me=slurm-campaign.sh

usage() { sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//'; }
bad() { echo "$me: $*" >&2; echo "$me: see '$me --help'" >&2; exit 2; }
die() { echo "$me: $*" >&2; exit 1; }
whole() { [[ $1 =~ ^[0-9]+$ ]]; }

config="" runs="" slices="" seed=0 out="" jobs=1 partition="" time_limit="" sbatch_extra="" pcmpc=${PCMPC:-}
wait=0 timeout_s=0
pass=()
need() { [ "$2" -ge 2 ] || bad "$1 needs a value"; }
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --runs) need "$1" $#; runs=$2; shift ;;
    --slices) need "$1" $#; slices=$2; shift ;;
    --seed) need "$1" $#; seed=$2; shift ;;
    -o|--out|--output) need "$1" $#; out=$2; shift ;;
    --jobs) need "$1" $#; jobs=$2; shift ;;
    --partition) need "$1" $#; partition=$2; shift ;;
    --time) need "$1" $#; time_limit=$2; shift ;;
    --sbatch) need "$1" $#; sbatch_extra=$2; shift ;;
    --pcmpc) need "$1" $#; pcmpc=$2; shift ;;
    --wait) wait=1 ;;
    --timeout) need "$1" $#; timeout_s=$2; shift ;;
    --shard) bad "--shard is set per array task by this script" ;;
    --replay) bad "--replay reruns one run; run it with pcmpc montecarlo directly" ;;
    --no-progress) ;;  # the slices never show progress
    --verbose|-v) pass+=("$1") ;;
    --controller) need "$1" $#; pass+=("$1" "$2"); shift ;;
    -*) pass+=("$1")
        # a pcmpc option's value goes along with it
        if [ $# -ge 2 ] && [[ $2 != -* ]]; then pass+=("$2"); shift; fi ;;
    *) [ -z "$config" ] || bad "one CONFIG only (got '$config' and '$1')"; config=$1 ;;
  esac
  shift
done
[ -n "$config" ] || bad "name the hierarchy file CONFIG"
[ -f "$config" ] || bad "CONFIG '$config' is not a file"
[ -n "$runs" ] || bad "--runs N is required"
[ -n "$slices" ] || bad "--slices K is required"
whole "$runs" && [ "$runs" -ge 1 ] || bad "--runs: expected a whole number >= 1, got '$runs'"
whole "$slices" && [ "$slices" -ge 1 ] || bad "--slices: expected a whole number >= 1, got '$slices'"
[ "$slices" -le "$runs" ] || bad "--slices $slices: more slices than runs ($runs) leaves slices empty"
whole "$seed" || bad "--seed: expected a whole number, got '$seed'"
whole "$jobs" && [ "$jobs" -ge 1 ] || bad "--jobs: expected a whole number >= 1, got '$jobs'"
whole "$timeout_s" || bad "--timeout: expected whole seconds, got '$timeout_s'"

for tool in sbatch scancel; do
  command -v "$tool" >/dev/null 2>&1 ||
    die "'$tool' not found: this needs the Slurm client commands of a cluster (Debian: slurm-client; scripts/local-slurm.sh starts a single-node Slurm on this machine)"
done
if [ -z "$pcmpc" ]; then
  if command -v pcmpc >/dev/null 2>&1; then pcmpc=$(command -v pcmpc)
  elif [ -x "$here/build/framework/pcmpc" ]; then pcmpc=$here/build/framework/pcmpc
  else die "pcmpc not found: name it with --pcmpc PATH or \$PCMPC, put it on PATH, or build it (scripts/setup.sh)"
  fi
fi
[ -x "$pcmpc" ] || { command -v "$pcmpc" >/dev/null 2>&1 && pcmpc=$(command -v "$pcmpc"); }
[ -x "$pcmpc" ] || die "pcmpc '$pcmpc' is not an executable"

abspath() { (cd "$(dirname "$1")" && echo "$(pwd)/$(basename "$1")"); }
config=$(abspath "$config")
pcmpc=$(abspath "$pcmpc")
name=$(basename "$config" .json)
[ -n "$out" ] || out="out/$name-slurm"
mkdir -p "$out/slurm" || die "cannot create '$out/slurm'"
out=$(cd "$out" && pwd)

# a wrong file fails here, once, and not in K array tasks
"$pcmpc" validate "$config" >/dev/null || die "pcmpc validate '$config' failed; nothing submitted"

q() { printf '%q ' "$@"; }
shard_dirs=()
for k in $(seq 1 "$slices"); do shard_dirs+=("$out/shard-$k"); done

cat >"$out/slurm/slices.sbatch" <<EOF
#!/bin/bash
# written by scripts/slurm-campaign.sh: $slices slices of one campaign, one per array task
#SBATCH --job-name=pcmpc-mc-$name
#SBATCH --array=0-$((slices - 1))
#SBATCH --cpus-per-task=$jobs
#SBATCH --output=$out/slurm/slice-%a.out
set -euo pipefail
k=\$((SLURM_ARRAY_TASK_ID + 1))
echo "slice \$k/$slices of $name on \$(hostname), job \${SLURM_ARRAY_JOB_ID}_\${SLURM_ARRAY_TASK_ID}"
exec $(q "$pcmpc") montecarlo $(q "$config") --runs $runs --seed $seed --shard "\$k/$slices" --jobs $jobs \\
  --no-progress -o "$out/shard-\$k"${pass[@]+ $(q "${pass[@]}")}
EOF

cat >"$out/slurm/merge.sbatch" <<EOF
#!/bin/bash
# written by scripts/slurm-campaign.sh: merges the $slices slices once all have succeeded
#SBATCH --job-name=pcmpc-merge-$name
#SBATCH --cpus-per-task=1
#SBATCH --output=$out/slurm/merge.out
set -euo pipefail
exec $(q "$pcmpc") merge $(q "${shard_dirs[@]}") -o $(q "$out/merged")
EOF

common=(--parsable --chdir="$PWD")
[ -z "$partition" ] || common+=(--partition="$partition")
read -r -a extra <<<"$sbatch_extra"
common+=(${extra[@]+"${extra[@]}"})
slice_opts=()
[ -z "$time_limit" ] || slice_opts+=(--time="$time_limit")

array_id=$(sbatch "${common[@]}" ${slice_opts[@]+"${slice_opts[@]}"} "$out/slurm/slices.sbatch") ||
  die "sbatch of the slices failed"
array_id=${array_id%%;*}
echo "$me: slices: job array $array_id (tasks 0-$((slices - 1)), shard = task + 1 of $slices), logs $out/slurm/slice-<task>.out"
merge_opts=(--dependency="afterok:$array_id" --kill-on-invalid-dep=yes)
if [ "$wait" -eq 0 ]; then
  merge_id=$(sbatch "${common[@]}" "${merge_opts[@]}" "$out/slurm/merge.sbatch") ||
    { scancel "$array_id" 2>/dev/null || true; die "sbatch of the merge failed; cancelled the slices"; }
  merge_id=${merge_id%%;*}
  echo "$me: merge: job $merge_id, after every slice has succeeded (cancelled if one fails), log $out/slurm/merge.out"
  echo "$me: the merged report will be $out/merged/report.json (runs in $out/merged/runs.jsonl)"
  exit 0
fi

# --wait: sbatch --wait returns when the merge job has ended. A failed slice cancels the merge
# (--kill-on-invalid-dep), and then sbatch --wait exits 0 too: the job states and the merged report
# decide, not its exit code.
wait_cmd=(sbatch "${common[@]}" "${merge_opts[@]}" --wait "$out/slurm/merge.sbatch")
[ "$timeout_s" -eq 0 ] || wait_cmd=(timeout "$timeout_s" "${wait_cmd[@]}")
limit=""
[ "$timeout_s" -eq 0 ] || limit=" (at most $timeout_s s)"
echo "$me: merge: a job after every slice has succeeded; waiting$limit"
set +e
merge_id=$("${wait_cmd[@]}")
rc=$?
set -e
merge_id=${merge_id%%;*}
# "task state exit-code" per array task, "merge state exit-code" for the merge (while slurmctld keeps them)
states() {
  scontrol -o show job "$array_id" 2>/dev/null | grep -o "ArrayTaskId=[^ ]*\|JobState=[^ ]*\|ExitCode=[^ ]*" |
    paste -d ' ' - - - | sed 's/[A-Za-z]*=//g' | sort -n || true
  [ -z "$merge_id" ] || scontrol -o show job "$merge_id" 2>/dev/null | grep -o "JobState=[^ ]*\|ExitCode=[^ ]*" |
    paste -d ' ' - - | sed 's/[A-Za-z]*=//g; s/^/merge /' || true
}
merge_state=$(states | awk '$1 == "merge" { print $2 }')
if [ "$rc" -ne 0 ] || [ "$merge_state" != "COMPLETED" ] || [ ! -f "$out/merged/report.json" ]; then
  if [ "$rc" -eq 124 ]; then
    echo "$me: timed out after $timeout_s s; cancelling jobs $array_id ${merge_id}" >&2
    scancel "$array_id" ${merge_id:+"$merge_id"} 2>/dev/null || true
    sleep 1
    merge_state=$(states | awk '$1 == "merge" { print $2 }')
  fi
  echo "$me: job states (array task or merge, state, exit code:signal):" >&2
  states | sed 's/^/  /' >&2
  for k in $(seq 0 $((slices - 1))); do
    f=$out/slurm/slice-$k.out
    [ -f "$f" ] || continue
    state=$(states | awk -v k="$k" '$1 == k { print $2 }')
    [ "$state" = "COMPLETED" ] || { echo "--- $f (task $k: ${state:-state unknown})" >&2; tail -n 20 "$f" >&2; }
  done
  [ ! -f "$out/slurm/merge.out" ] || { echo "--- $out/slurm/merge.out" >&2; tail -n 20 "$out/slurm/merge.out" >&2; }
  die "the campaign did not complete (merge job ${merge_id:-?}: ${merge_state:-no state}); logs in $out/slurm/; the same command resumes it"
fi
cat "$out/slurm/merge.out"
echo "$me: merged report: $out/merged/report.json (runs in $out/merged/runs.jsonl; jobs $array_id and $merge_id)"
