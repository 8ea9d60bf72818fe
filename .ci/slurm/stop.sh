#!/usr/bin/env bash
# Stop the daemons .ci/slurm/start.sh started, by the PIDs it recorded
# in $SLURM_CI_STATE. Safe to call when nothing runs.
set -uo pipefail

STATE="${SLURM_CI_STATE:-${TMPDIR:-/tmp}/granpipe-slurm}"

# Jobs still running (a run that timed out) would outlive their slurmd.
if [[ -s "$STATE/slurmctld.pid" ]] && kill -0 "$(cat "$STATE/slurmctld.pid")" 2>/dev/null; then
    scancel --full --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 30); do
        [[ -z "$(squeue -h -t RUNNING,COMPLETING,PENDING 2>/dev/null)" ]] && break
        sleep 1
    done
fi

# Node daemon first, then the controller, munged last
# because the other two authenticate through it while shutting down.
for daemon in slurmd slurmctld munged; do
    pidfile="$STATE/$daemon.pid"
    [[ -s "$pidfile" ]] || continue
    pid="$(cat "$pidfile")"
    if kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid"
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
        if kill -0 "$pid" 2>/dev/null; then
            echo "[slurm-ci] $daemon ($pid) ignored SIGTERM, sending SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null
        fi
    fi
    rm -f "$pidfile"
done
echo "[slurm-ci] daemons stopped" >&2
