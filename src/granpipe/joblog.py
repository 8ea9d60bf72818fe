"""The log of one workflow job: where it ran, then whatever the job reports."""

import os
import platform
import sys
from pathlib import Path

from granpipe import __version__

# Variables that say which scheduler allocation a job ran in; a rule's log
# records them so that a cluster run can be audited job by job.
SCHEDULER_VARIABLES = ("SLURM_JOB_ID", "SLURM_JOB_NAME", "SLURM_JOB_NODELIST")


def job_header(environ=os.environ) -> str:
    """One line per fact: package version, host, process, scheduler job (if any)."""
    lines = [f"granpipe {__version__} on {platform.node()}, pid {os.getpid()}"]
    lines += [f"{name}={environ[name]}" for name in SCHEDULER_VARIABLES if name in environ]
    return "\n".join(lines) + "\n"


def log_to(path: str | Path):
    """Send this process's stderr (warnings, tracebacks, progress notes) to the job log.

    The log starts with :func:`job_header`; it is line-buffered, so a job
    killed mid-way still leaves what it had reported.
    """
    log = open(path, "w", buffering=1)
    log.write(job_header())
    sys.stderr = log
    return log
