#!/usr/bin/env bash
# A sweep on a real batch scheduler: installs Debian's slurm-wlm and munge
# when they are missing, starts a one-node cluster of its own (slurmctld and
# slurmd on this machine, on ports of their own, config and state in a
# scratch folder), submits problems/cluster/sweep.sbatch as a job array for
# tests/slurm/sweep.toml and checks that
#   1. the array's `trident index` equals the same sweep run locally;
#   2. an array task killed part-way (scancel) and requeued resumes with no
#      case lost or run twice, and leaves no temporary file.
# Needs root (or sudo) and a release build of trident: TRIDENT, else
# ${CARGO_TARGET_DIR:-target}/release/trident. Prints "N passed, N failed".
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
trident=${TRIDENT:-${CARGO_TARGET_DIR:-$root/target}/release/trident}
case $trident in /*) ;; *) trident=$root/$trident ;; esac
[ -x "$trident" ] || { echo "no trident at $trident: cargo build --release first" >&2; exit 2; }
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
started=$(date +%s)

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  $sudo apt-get update -qq
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

work=$(mktemp -d /tmp/trident-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  # Only the daemons this script started, by their process ids. slurmctld
  # writes its state on SIGTERM, so the folder is removed once they are gone
  # (removing it sooner raced that write and failed CI once).
  for pid in "${pids[@]}"; do $sudo kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 100); do $sudo kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  done
  rm -rf "$work" 2>/dev/null || { sleep 1; rm -rf "$work" || echo "left $work behind" >&2; }
}
trap cleanup EXIT

# munge: the key the package made, or one of our own; munged as user munge.
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
  if [ ! -s /etc/munge/munge.key ]; then
    $sudo mkdir -p /etc/munge
    $sudo dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    $sudo chown munge:munge /etc/munge/munge.key
    $sudo chmod 400 /etc/munge/munge.key
  fi
  $sudo mkdir -p /run/munge /var/log/munge /var/lib/munge
  $sudo chown munge:munge /run/munge /var/log/munge /var/lib/munge
  $sudo -u munge /usr/sbin/munged 2>/dev/null || $sudo runuser -u munge -- /usr/sbin/munged
  pids+=("$(cat /run/munge/munged.pid)")
  for _ in $(seq 50); do munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi

host=$(hostname -s)
cpus=$(nproc)
memory=$(awk '/MemTotal/ { print int($2 / 1024 / 2) }' /proc/meminfo)
mkdir -p "$work/state" "$work/spool" "$work/logs"
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=trident-ci
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobRequeue=1
ReturnToService=2
MpiDefault=none
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/logs/slurmctld.log
SlurmdLogFile=$work/logs/slurmd.log
NodeName=$host CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
$sudo env SLURM_CONF="$SLURM_CONF" slurmctld -i
for _ in $(seq 100); do [ -s "$work/slurmctld.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/slurmctld.pid")")
$sudo env SLURM_CONF="$SLURM_CONF" slurmd
for _ in $(seq 100); do [ -s "$work/slurmd.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/slurmd.pid")")
for _ in $(seq 300); do sinfo -h -o %T 2>/dev/null | grep -qx idle && break; sleep 0.2; done
sinfo -h -o %T | grep -qx idle || { echo "the node did not come up" >&2; cat "$work/logs/"*.log >&2; exit 1; }

say() { echo "slurm, at $(($(date +%s) - started)) s: $*"; }
say "one node up"
passed=0
failed=0
check() { # check NAME COMMAND...: one verdict line
  if "$@"; then passed=$((passed + 1)); echo "ok: $name"; else failed=$((failed + 1)); echo "FAILED: $name"; fi
}

# Waits for every job of array $1 to leave the queue; fails past $2 seconds.
wait_for() {
  local deadline=$(($(date +%s) + $2))
  while squeue -h -j "$1" 2>/dev/null | grep -q .; do
    [ "$(date +%s)" -lt "$deadline" ] || { echo "job $1 still queued after $2 s" >&2; return 1; }
    sleep 0.2
  done
}

# sweep.csv without the columns that time the steps, which differ run to run.
untimed() {
  python3 - "$1" <<'EOF'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, c in enumerate(rows[0]) if not c.startswith("step_time_us.")]
for r in rows:
    print(",".join(r[i] for i in keep))
EOF
}

problem=$root/tests/slurm/sweep.toml
script=$root/problems/cluster/sweep.sbatch
export TRIDENT=$trident

# The same sweep run locally, the reference.
"$trident" run "$problem" --out "$work/local" >/dev/null
untimed "$work/local/sweep.csv" >"$work/local.csv"
say "the sweep run locally"

# 1. The array: four tasks of two cases each, then the index.
name="a job array's index equals the sweep run locally"
job=$(cd "$work" && sbatch --parsable --array=1-4 "$script" "$problem" "$work/array")
wait_for "$job" 300
say "the array done"
"$trident" index "$work/array" >/dev/null
untimed "$work/array/sweep.csv" >"$work/array.csv"
check cmp -s "$work/local.csv" "$work/array.csv"

# 2. Two tasks of four cases each; the first killed once a case of its
#    shard is complete, then requeued.
name="a task killed part-way and requeued resumes with no case lost or run twice"
job=$(cd "$work" && sbatch --parsable --array=1-2 "$script" "$problem" "$work/killed")
first=${job}_1
complete() { find "$work/killed" -path '*/case-*/summary.json' 2>/dev/null | sort; }
for _ in $(seq 600); do
  # Shard 1 owns cases 0, 2, 4 and 6.
  done_1=$(complete | grep -cE 'case-00[0246]/' || true)
  [ "$done_1" -ge 1 ] && break
  sleep 0.05
done
scancel --signal=KILL "$first"
for _ in $(seq 100); do squeue -h -j "$first" | grep -q . || break; sleep 0.1; done
at_kill=$(complete | grep -cE 'case-00[0246]/' || true)
echo "killed shard 1 of 2 with $at_kill of its 4 cases complete"
before=$(complete | xargs -r stat -c '%n %Y' | grep -E 'case-00[0246]/' || true)
scontrol requeue "$first"
# Slurm holds a requeued job back by a begin time (over two minutes here); not here.
scontrol update JobId="$first" StartTime=now
wait_for "$job" 300
say "the requeued task done"
"$trident" index "$work/killed" >/dev/null
untimed "$work/killed/sweep.csv" >"$work/killed.csv"
resumed_ok() {
  [ "$at_kill" -ge 1 ] && [ "$at_kill" -lt 4 ] || { echo "the kill was not part-way ($at_kill of 4)" >&2; return 1; }
  cmp -s "$work/local.csv" "$work/killed.csv" || { diff "$work/local.csv" "$work/killed.csv" >&2; return 1; }
  # The cases complete before the kill were not run again.
  local after
  after=$(complete | xargs -r stat -c '%n %Y' | grep -E 'case-00[0246]/')
  while read -r line; do
    [ -z "$line" ] || grep -qxF "$line" <<<"$after" || { echo "run again: $line" >&2; return 1; }
  done <<<"$before"
  ! find "$work/killed" -name '*.tmp' | grep -q .
}
check resumed_ok

echo "slurm: $(($(date +%s) - started)) s"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
