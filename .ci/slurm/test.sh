#!/usr/bin/env bash
# The smoke workflow on a real one-node SLURM cluster, compared with a local
# run: `bash .ci/slurm/test.sh` from anywhere (root; .ci/run calls it).
#
# 1. start munged, slurmctld, slurmd (.ci/slurm/start.sh; installs them),
# 2. run config/smoke.yaml locally (-j2) and with --profile profiles/slurm-ci,
#    each in its own copy of the working tree,
# 3. check that every job ran inside a SLURM job, that the SLURM jobs
#    compiled no kernel (they load the local run's numba cache) and that both
#    runs wrote the same netCDF values (.ci/slurm/check.py),
# 4. always stop the daemons by their PIDs (.ci/slurm/stop.sh).
# SLURM_TEST_LOCAL_RUN names a folder where config/smoke.yaml has already run
# locally, complete, from this same tree and install (.ci/run passes its
# first stage's run): the SLURM run is compared with that one, and no local
# run is made. Its numba cache (results/.numba, the workflow's default) is
# the SLURM run's too.
# SLURM_TEST_TIMEOUT bounds each Snakemake run [s] (default 900); the
# executor waits forever for a job it cannot see, so never run it unbounded.
# SLURM_TEST_KEEP=1 keeps the copies for inspection.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
limit="${SLURM_TEST_TIMEOUT:-900}"
python="${PYTHON:-python3}"

log() { echo "[slurm-test] $*" >&2; }

command -v snakemake >/dev/null || { log "snakemake not on PATH"; exit 1; }
"$python" -c "import snakemake_executor_plugin_slurm" 2>/dev/null || {
    log "snakemake-executor-plugin-slurm missing: pip install -e '.[test]'"; exit 1; }

"$python" "$here/check.py" profiles "$repo"

work="$(mktemp -d "${TMPDIR:-/tmp}/granpipe-slurm-test.XXXXXX")"
if [[ -n "${SLURM_TEST_LOCAL_RUN:-}" ]]; then
    local_run="$(cd "$SLURM_TEST_LOCAL_RUN" && pwd)"
    sides=(slurm)
else
    local_run="$work/local"
    sides=(local slurm)
fi
# Both runs share one numba cache: the local run compiles, the SLURM run loads.
export NUMBA_CACHE_DIR="$local_run/results/.numba"
mkdir -p "$NUMBA_CACHE_DIR"

cleanup() {
    rc=$?
    bash "$here/stop.sh" || true
    if [[ "${SLURM_TEST_KEEP:-0}" == 1 || $rc -ne 0 ]]; then
        log "runs kept in $work"
    else
        rm -rf "$work"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# The files a fresh clone would have (tracked, or new and not ignored).
for side in "${sides[@]}"; do
    mkdir -p "$work/$side"
    git -C "$repo" ls-files -z --cached --others --exclude-standard \
        | tar -C "$repo" --null -T - --ignore-failed-read -cf - 2>/dev/null \
        | tar -xf - -C "$work/$side"
done

bash "$here/start.sh"

# Both runs import the installed granpipe; if its sources change in between
# (an editable install being edited), results may differ for that alone.
package_hash() {
    "$python" -c 'import granpipe, hashlib, pathlib
root = pathlib.Path(granpipe.__file__).parent
print(hashlib.sha256(b"".join(p.read_bytes() for p in sorted(root.rglob("*.py")))).hexdigest())'
}
package_before="$(package_hash)"

if [[ -n "${SLURM_TEST_LOCAL_RUN:-}" ]]; then
    log "comparing with the local run in $local_run"
else
    t0=$SECONDS
    log "local run (-j2)"
    (cd "$local_run" && timeout "$limit" snakemake -j2 --configfile config/smoke.yaml \
        >"$work/local.log" 2>&1) || { tail -n 40 "$work/local.log" >&2; log "local run failed"; exit 1; }
    log "local run done in $((SECONDS - t0)) s"
fi
# The SLURM run loads a copy of that cache, its own: another process that
# compiles into the local run's cache meanwhile (CI runs the slow tests beside
# this test) can neither fail nor pass the check below.
cp -a "$NUMBA_CACHE_DIR" "$work/numba"
export NUMBA_CACHE_DIR="$work/numba"
compiled_before="$(find "$NUMBA_CACHE_DIR" -type f -printf "%P %T@\n" 2>/dev/null | sort)"
t1=$SECONDS
log "SLURM run (--profile profiles/slurm-ci)"
if ! (cd "$work/slurm" && timeout "$limit" snakemake --profile profiles/slurm-ci \
    --configfile config/smoke.yaml >"$work/slurm.log" 2>&1); then
    tail -n 60 "$work/slurm.log" >&2
    squeue --states=all >&2 || true
    find "$work/slurm/.snakemake/slurm_logs" -name '*.log' -exec tail -n 20 {} + >&2 || true
    log "SLURM run failed (or ran past ${limit} s)"
    exit 1
fi
log "SLURM run done in $((SECONDS - t1)) s"
if [[ "$(package_hash)" != "$package_before" ]]; then
    log "WARNING: granpipe's sources changed during the test;" \
        "a difference found below may come from that edit"
fi

if [[ "$(find "$NUMBA_CACHE_DIR" -type f -printf "%P %T@\n" 2>/dev/null | sort)" != "$compiled_before" ]]; then
    log "the SLURM jobs compiled kernels again: they did not find the local run's numba cache" \
        "in $NUMBA_CACHE_DIR"
    exit 1
fi
log "the SLURM jobs compiled nothing: they loaded the local run's numba cache"

"$python" "$here/check.py" run "$local_run" "$work/slurm"
log "passed in $SECONDS s"
