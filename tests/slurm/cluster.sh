#!/usr/bin/env bash
# A one-node Slurm cluster in a temporary folder, and a cutface sweep plan through it.
#
# Usage: cluster.sh CUTFACE PLAN OUT WORK KILL_RUN
#   CUTFACE   the cutface binary
#   PLAN      a plan written by `cutface simulate --config … --sweep … --plan PLAN`
#   OUT       the plan's output folder (its `out`)
#   WORK      an empty folder for the cluster's configuration, state and logs
#   KILL_RUN  the name of a run of shard 1 (of 4): its task is cancelled while it runs;
#             `-`: no cancel, just the array and its merge, timed (the README's timing table)
#
# What it does: starts slurmctld and slurmd (auth/none, loopback only, ports chosen at random,
# everything under WORK), writes the plan's job script with `cutface slurm --shards 4`,
# submits it with sbatch (4 array tasks, the first submits the dependent merge job), cancels
# task 1 while it runs KILL_RUN, waits for the queue to drain (the merge job then lists the
# run as missing; its merge.json is kept as WORK/merge_after_kill.json), resubmits task 1
# alone (`sbatch --array=1`), waits again, and stops the cluster. The caller compares the
# merged tables with a single-process run of the same plan.
#
# Exit status: 0 done, 77 skipped (no Slurm, or not root: slurmd must run as root to start
# jobs), anything else a failure. Stops only the daemons it started (by their pid files).
set -euo pipefail

CUTFACE=$1
PLAN=$2
OUT=$3
WORK=$4
KILL_RUN=$5

skip() {
  echo "SKIPPED: $*"
  exit 77
}
for c in slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$c" >/dev/null || skip "no \`$c\` on PATH (install the slurm-wlm package)"
done
[ "$(id -u)" = 0 ] || skip "not root: slurmd must run as root to start jobs"

HOST=$(hostname -s)
PORT=$((20000 + RANDOM % 20000))
mkdir -p "$WORK/state" "$WORK/spool" "$WORK/log"
CONF=$WORK/slurm.conf
cat >"$CONF" <<EOF
ClusterName=cutface-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=2
MinJobAge=300
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$CONF

PIDS=()
stop() {
  scontrol shutdown >/dev/null 2>&1 || true
  for p in "${PIDS[@]}"; do
    for _ in $(seq 50); do
      kill -0 "$p" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$p" 2>/dev/null; then kill "$p" || true; fi
  done
}
trap stop EXIT

# The daemons fork; their pid files appear a moment after the command returns.
pid_of() {
  for _ in $(seq 100); do
    [ -s "$1" ] && { cat "$1"; return 0; }
    sleep 0.05
  done
  echo "no pid file $1"; tail -n 20 "$WORK"/log/*.log; exit 1
}
slurmctld -c -f "$CONF"
PIDS+=("$(pid_of "$WORK/slurmctld.pid")")
slurmd -f "$CONF" -N "$HOST"
PIDS+=("$(pid_of "$WORK/slurmd.pid")")
for _ in $(seq 300); do
  sinfo -h -o %T 2>/dev/null | grep -qx idle && break
  sleep 0.1
done
sinfo -h -o %T | grep -qx idle || {
  echo "the node did not come up"; sinfo; tail -n 20 "$WORK"/log/*.log; exit 1
}
echo "slurm $(sinfo -V | cut -d' ' -f2) up on $HOST, ports $PORT/$((PORT + 1))"

drain() {
  for _ in $(seq 3000); do
    [ -z "$(squeue -h -o %i)" ] && return 0
    sleep 0.2
  done
  echo "the queue did not drain in 10 minutes"; squeue; exit 1
}

"$CUTFACE" slurm --plan "$PLAN" --out "$WORK/job.sh" --shards 4 --cpus 1 --job-name cfxtest
t0=$(date +%s.%N)
JOB=$(sbatch --parsable "$WORK/job.sh")
echo "submitted array job $JOB"
if [ "$KILL_RUN" = - ]; then
  drain
  awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "array + merge: %.1f s\n", b - a }'
  ls "$OUT/slurm"
  exit 0
fi
# Cancel task 1 while its run is under way (its folder has its first file, no result yet).
for _ in $(seq 1200); do
  [ -e "$OUT/runs/$KILL_RUN/tool_start.stl" ] && break
  sleep 0.1
done
[ -e "$OUT/runs/$KILL_RUN/tool_start.stl" ] || { echo "task 1 never started $KILL_RUN"; exit 1; }
scancel "${JOB}_1"
echo "cancelled task ${JOB}_1 during $KILL_RUN"
drain
t1=$(date +%s.%N)
cp "$OUT/merge.json" "$WORK/merge_after_kill.json"
JOB2=$(sbatch --parsable --array=1 "$WORK/job.sh")
echo "resubmitted task 1 as job $JOB2"
drain
t2=$(date +%s.%N)
awk -v a="$t0" -v b="$t1" -v c="$t2" \
  'BEGIN { printf "array + merge: %.1f s; task 1 again + merge: %.1f s\n", b - a, c - b }'
ls "$OUT/slurm"
