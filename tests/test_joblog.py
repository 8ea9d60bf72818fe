"""A workflow job's log names where it ran (the SLURM test audits rule logs by it)."""

import sys

from granpipe import __version__
from granpipe.joblog import job_header, log_to


def test_header_names_the_slurm_job_only_under_slurm():
    under_slurm = job_header({"SLURM_JOB_ID": "4711", "SLURM_JOB_NODELIST": "node7"})
    assert "SLURM_JOB_ID=4711\n" in under_slurm and "SLURM_JOB_NODELIST=node7\n" in under_slurm
    assert under_slurm.startswith(f"granpipe {__version__} on ")
    assert "SLURM" not in job_header({"HOME": "/root"})


def test_log_to_writes_the_header_then_stderr(tmp_path, monkeypatch):
    monkeypatch.setenv("SLURM_JOB_ID", "12")
    monkeypatch.setattr(sys, "stderr", sys.stderr)  # restored after the test
    log = log_to(tmp_path / "job.log")
    print("a warning", file=sys.stderr)
    log.close()
    lines = (tmp_path / "job.log").read_text().splitlines()
    assert lines[0].startswith("granpipe ") and "SLURM_JOB_ID=12" in lines
    assert lines[-1] == "a warning"
