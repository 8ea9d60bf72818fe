#!/usr/bin/env bash
# Bring up a throwaway one-node SLURM cluster (munged, slurmctld, slurmd)
# on this machine, without systemd, for .ci/slurm/test.sh.
#
# Idempotent: installs Debian's slurm-wlm and munge only when missing and
# does nothing when the node already answers as idle. Needs root.
# Daemon PIDs, spool and logs go to $SLURM_CI_STATE (default
# ${TMPDIR:-/tmp}/granpipe-slurm); .ci/slurm/stop.sh stops them by PID.
# No accounting (no slurmdbd), so `sacct` does not work: the profile in
# profiles/slurm-ci/ makes the executor poll `squeue` instead.
set -euo pipefail

STATE="${SLURM_CI_STATE:-${TMPDIR:-/tmp}/granpipe-slurm}"
CONF=/etc/slurm/slurm.conf  # where Debian's SLURM clients look by default

log() { echo "[slurm-ci] $*" >&2; }

node_state() { sinfo -h -N -o '%T' 2>/dev/null | head -n1; }

if [[ "$(id -u)" -ne 0 ]]; then
    log "must run as root (installs packages, starts daemons)"; exit 1
fi

if command -v sinfo >/dev/null && [[ "$(node_state)" == idle ]]; then
    log "cluster already up: $(sinfo -h -N -o '%N %T %c CPUs %m MB')"; exit 0
fi

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v munged >/dev/null; then
    log "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

pid_alive() { [[ -s "$1" ]] && kill -0 "$(cat "$1")" 2>/dev/null; }

# A run killed before stop.sh (a session that ended mid-CI) leaves its jobs
# in the controller's saved state and its scripts in slurmd's spool. A new
# controller recovers them, holds the node's CPUs for jobs nobody runs, and
# the node never turns idle. With no daemon of ours alive, nothing there is
# anyone's, so start from empty state.
if ! pid_alive "$STATE/slurmctld.pid" && ! pid_alive "$STATE/slurmd.pid"; then
    rm -rf "$STATE/slurmctld" "$STATE/slurmd"
fi
mkdir -p "$STATE"/{slurmctld,slurmd}
host="$(hostname -s)"
cpus="$(nproc)"
# RealMemory above what slurmd finds makes the node INVAL, so stay below it.
mem_total_mb=$(( $(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024 ))
real_mb=$(( mem_total_mb * 9 / 10 ))
# Without DefMemPerCPU a job with no --mem is given the whole node's memory
# and jobs run one at a time.
def_mem_per_cpu=$(( real_mb / cpus / 2 ))

cat > "$CONF" <<CONFEOF
# Written by .ci/slurm/start.sh: a one-node test cluster, no accounting.
ClusterName=granpipe-ci
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
# Containers often lack a usable cgroup tree; track processes by /proc.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# Use the CPUs and memory written here even if slurmd counts the
# hardware differently (sockets vs cores inside VMs).
SlurmdParameters=config_overrides
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
# The executor polls squeue, which only shows a finished job for
# MinJobAge seconds; keep it well above 3x the first status-check delay.
MinJobAge=300
ReturnToService=2
InactiveLimit=0
KillWait=10
StateSaveLocation=${STATE}/slurmctld
SlurmdSpoolDir=${STATE}/slurmd
SlurmctldPidFile=${STATE}/slurmctld.pid
SlurmdPidFile=${STATE}/slurmd.pid
SlurmctldLogFile=${STATE}/slurmctld.log
SlurmdLogFile=${STATE}/slurmd.log
DefMemPerCPU=${def_mem_per_cpu}
NodeName=${host} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${real_mb} State=UNKNOWN
PartitionName=ci Nodes=${host} Default=YES MaxTime=INFINITE State=UP
CONFEOF
log "wrote $CONF: node ${host}, ${cpus} CPUs, ${real_mb} MB, DefMemPerCPU=${def_mem_per_cpu}"

# munge: the Debian package creates a key; make one if it is missing.
if [[ ! -s /etc/munge/munge.key ]]; then
    mungekey --create --keyfile=/etc/munge/munge.key
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
fi
install -d -o munge -g munge -m 0755 /run/munge
# A munged that already runs is left alone, and so is not stopped later.
if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- munged
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.2; done
    cp /run/munge/munged.pid "$STATE/munged.pid"
fi
munge -n | unmunge >/dev/null

pid_alive "$STATE/slurmctld.pid" || slurmctld -i
pid_alive "$STATE/slurmd.pid" || slurmd

for _ in $(seq 120); do
    [[ "$(node_state)" == idle ]] && break
    sleep 0.5
done
if [[ "$(node_state)" != idle ]]; then
    log "node not idle after 60 s: $(sinfo -N -l 2>&1 || true)"
    tail -n 20 "$STATE/slurmctld.log" "$STATE/slurmd.log" >&2 || true
    exit 1
fi
log "cluster up: $(sinfo -h -N -o '%N %T %c CPUs %m MB')"
