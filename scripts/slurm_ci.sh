#!/usr/bin/env bash
# A single-node Slurm cluster on this machine for the tests that submit array jobs: installs
# Debian's slurm-wlm and munge, writes a minimal slurm.conf (this host, its CPUs, its memory
# less a margin) under a temporary folder, starts munged, slurmctld and slurmd in the
# foreground as background jobs (their pids recorded, stopped by pid on exit), waits for the
# node to be idle, then runs the Slurm tests with CUBIST_SLURM=1 so that they fail rather
# than skip when something is missing.
#
# Usage: scripts/slurm_ci.sh [cargo test arguments...]   (run as root)
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "== installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

work=$(mktemp -d /tmp/cubist-slurm.XXXXXX)
pids=()
stop() {
    for pid in "${pids[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        wait "$pid" 2>/dev/null || true
    done
}
trap stop EXIT

host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
# Head room for the daemons and the test process itself.
real_mb=$(( mem_mb > 2048 ? mem_mb - 1024 : mem_mb / 2 ))
mkdir -p "$work/state" "$work/spool" "$work/munge" /run/munge
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=cubist-ci
SlurmctldHost=$host
AuthType=auth/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
NodeName=$host CPUs=$cpus RealMemory=$real_mb State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

if [ ! -s /etc/munge/munge.key ]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    chmod 400 /etc/munge/munge.key
fi
echo "== starting munged, slurmctld, slurmd (logs in $work)"
munged --foreground --force --socket=/run/munge/munge.socket.2 \
    --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" >"$work/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S /run/munge/munge.socket.2 ] && break; sleep 0.1; done
slurmctld -D -i >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D >"$work/slurmd.out" 2>&1 &
pids+=($!)

state=""
for _ in $(seq 120); do
    state=$(sinfo -h -N -o '%t' 2>/dev/null | head -n1 || true)
    [ "$state" = "idle" ] && break
    sleep 0.5
done
if [ "$state" != "idle" ]; then
    echo "the Slurm node did not come up (state: '${state:-none}'); logs:" >&2
    tail -n 20 "$work"/*.log "$work"/*.out >&2 || true
    exit 1
fi
sinfo

echo "== Slurm tests"
CUBIST_SLURM=1 cargo test -p cubist-e2e --test slurm --locked "$@"
