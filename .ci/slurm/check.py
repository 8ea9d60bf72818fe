"""Checks of .ci/slurm/test.sh: a SLURM run of the smoke workflow against a local one.

    python .ci/slurm/check.py profiles REPO
        the SLURM profiles group the same rules the same way
    python .ci/slurm/check.py run LOCAL_DIR SLURM_DIR
        every job of the local run ran inside a SLURM job of the SLURM run,
        and both runs wrote the same netCDF files with the same values

Proof that a job ran under SLURM: the executor names each job's SLURM log
after its SLURM job id (.snakemake/slurm_logs/**/<id>.log, kept by
slurm-keep-successful-logs), the log shows the Snakemake job that ran
inside that allocation, and the id is one the executor reported as
submitted; and every rule log records that id (SLURM_JOB_ID=<id>, written
by granpipe.joblog).
"""

import json
import re
import sys
from pathlib import Path

import xarray as xr
import yaml

# Local-only rules: they have no action and never become cluster jobs.
LOCAL_RULES = {"all"}
# Variables that measure wall-clock time (Fig. 8's cost axis) differ between
# any two runs; every other variable must be equal. Attributes (wall_clock_s,
# history) are not compared. Not just "wall": wall_force is physics.
TIMING = re.compile(r"wall[ _-]?(clock|time)", re.IGNORECASE)

JOB_BLOCK = re.compile(
    r"^\s*(?:local)?rule (?P<rule>\w+):\n(?P<body>(?:\s{4,}\S.*\n)+)", re.MULTILINE
)
SUBMITTED = re.compile(r"has been submitted with SLURM jobid (\d+)")


def fail(message):
    print(f"check.py: FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def job_outputs(text):
    """{(rule, output line)} of the job blocks Snakemake printed in text."""
    jobs = set()
    for block in JOB_BLOCK.finditer(text):
        body = block.group("body")
        output = re.search(r"^\s+output: (.*)$", body, re.MULTILINE)
        if output:
            jobs.add((block.group("rule"), output.group(1).strip()))
    return jobs


def main_log(workdir):
    """The newest Snakemake log in workdir that lists jobs: the run's, not that
    of a later --report or --lint in the same folder (they log too)."""
    logs = sorted((workdir / ".snakemake" / "log").glob("*.snakemake.log"))
    runs = [text for text in (log.read_text() for log in logs) if JOB_BLOCK.search(text)]
    if not runs:
        fail(f"no Snakemake log of a run in {workdir}")
    return runs[-1]


def check_profiles(repo):
    profiles = {
        name: yaml.safe_load((repo / "profiles" / name / "config.yaml").read_text())
        for name in ("slurm", "slurm-ci")
    }
    groups = {name: sorted(p.get("groups", [])) for name, p in profiles.items()}
    if groups["slurm"] != groups["slurm-ci"]:
        fail(f"profiles group rules differently: {groups}")
    print(f"check.py: both profiles group {len(groups['slurm'])} rules alike")


def check_ran_under_slurm(local, slurm):
    expected = {
        job for job in job_outputs(main_log(local)) if job[0] not in LOCAL_RULES
    }
    if not expected:
        fail("the local run's log lists no jobs")
    submitted = set(SUBMITTED.findall(main_log(slurm)))
    if not submitted:
        fail("the SLURM run submitted no SLURM jobs")
    ran = {}
    for log in (slurm / ".snakemake" / "slurm_logs").rglob("*.log"):
        if log.stem not in submitted:
            fail(f"{log} is not named after a submitted SLURM job id")
        for job in job_outputs(log.read_text()):
            ran[job] = log.stem
    missing = expected - ran.keys()
    if missing:
        fail(f"{len(missing)} jobs ran outside SLURM: {sorted(missing)[:5]}")
    print(
        f"check.py: all {len(expected)} jobs ran inside "
        f"{len(set(ran.values()))} SLURM jobs ({len(submitted)} submitted)"
    )

    # Every rule log starts with granpipe.joblog's header, which names the
    # SLURM job the rule ran in: each must be one the executor submitted.
    rule_logs = sorted((slurm / "results" / "logs").rglob("*.log"))
    if not rule_logs:
        fail(f"the SLURM run wrote no rule logs under {slurm / 'results' / 'logs'}")
    wrong = [
        str(log)
        for log in rule_logs
        if not set(re.findall(r"^SLURM_JOB_ID=(\d+)$", log.read_text(), re.MULTILINE))
        & submitted
    ]
    if wrong:
        fail(f"{len(wrong)} rule logs record no submitted SLURM_JOB_ID: {wrong[:5]}")
    print(f"check.py: all {len(rule_logs)} rule logs record a submitted SLURM_JOB_ID")


def without_timing(ds):
    ds = ds.drop_vars(
        [
            name
            for name, var in ds.variables.items()
            if TIMING.search(f"{name} {var.attrs.get('long_name', '')}")
        ]
    )
    if "run_meta" in ds.variables:  # a batch file: each run's attributes, as JSON
        ds = ds.assign(run_meta=(ds["run_meta"].dims, [untimed_meta(text) for text in ds["run_meta"].values]))
    return ds


def untimed_meta(text):
    meta = json.loads(str(text))
    meta["attrs"] = {k: v for k, v in meta["attrs"].items() if not TIMING.search(k)}
    return json.dumps(meta, sort_keys=True)


def check_same_results(local, slurm):
    files = {
        side: sorted(p.relative_to(root) for p in (root / "results").rglob("*.nc"))
        for side, root in (("local", local), ("slurm", slurm))
    }
    if files["local"] != files["slurm"]:
        only = set(files["local"]) ^ set(files["slurm"])
        fail(f"the runs wrote different netCDF files: {sorted(map(str, only))[:5]}")
    if not files["local"]:
        fail("the local run wrote no netCDF files")
    for rel in files["local"]:
        with xr.open_dataset(local / rel) as a, xr.open_dataset(slurm / rel) as b:
            try:
                xr.testing.assert_equal(without_timing(a), without_timing(b))
            except AssertionError as err:
                fail(f"{rel} differs between the runs:\n{err}")
    print(f"check.py: all {len(files['local'])} netCDF files equal the local run's")


if __name__ == "__main__":
    command, *args = sys.argv[1:]
    if command == "profiles":
        check_profiles(Path(args[0]))
    elif command == "run":
        local, slurm = map(Path, args)
        check_ran_under_slurm(local, slurm)
        check_same_results(local, slurm)
    else:
        fail(f"unknown command {command}")
