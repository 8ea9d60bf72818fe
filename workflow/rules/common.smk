# Glue between Snakemake and granpipe.workflow, where the logic lives as plain
# functions with unit tests (points, studies, batches, file names, checks):
# config in, names out. Nothing here deletes or writes a file: the parse step
# runs on every call (dry runs, --lint, --report) and in every cluster job.
import math
import os
import re
import sys
from pathlib import Path

from granpipe.tempfiles import remove_stale_temporaries
from granpipe.workflow.canonical import canonicalise
from granpipe.workflow import (
    DIRECTIONS,
    FIGURES,
    STATES_STUDIES,
    SWEEP_STUDIES,
    ConfigError,
    Plan,
    checkpoint_folder,
    damaged_files,
    figure_hash,
    stage_hashes,
    validate_schema,
)

# Compiled numba kernels are cached under the project and shared by all jobs,
# so that only the first job of a fresh checkout pays for compilation.
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path("results/.numba").resolve()))

# Keys in one order before anything reads them: params then compare by content.
canonicalise(config)

try:
    validate_schema(
        config, Path(workflow.basedir) / "workflow/schemas/config.schema.yaml"
    )
    PLAN = Plan.from_config(config)
except ConfigError as err:
    # The user's to fix, not a bug: one paragraph naming the key, no traceback.
    sys.exit(f"Error in the workflow config: {err}")

SOURCES = stage_hashes()
FIGURE_SOURCES = {figure: figure_hash(figure) for figure in FIGURES}


def scans_pattern(scans):
    """A wildcard constraint that matches exactly these scans (none: nothing)."""
    return "|".join(re.escape(scan) for scan in sorted(scans)) or "(?!)"


# simulate makes a batch's runs and summaries, simulate_runs the runs alone
UNSUMMARISED_SCANS = scans_pattern(PLAN.unsummarised_scans)
SUMMARISED_SCANS = scans_pattern(
    {scan for scan, _ in PLAN.batches} - PLAN.unsummarised_scans
)


def rule_resources(name):
    return config["resources"][name]


def batch_runs(wildcards):
    """{file name in the batch folder: run}; a changed run reruns the batch."""
    return PLAN.batch_runs(wildcards.scan, wildcards.bin)


def simulate_runtime(wildcards):
    """Minutes for a batch: its runs times the per-run estimate (the occupation
    study's long runs too: 20,000 periods at N = 5, 50 Hz cost about 8 s)."""
    per_run = rule_resources("simulate")["runtime_per_run"]
    return math.ceil(per_run * len(PLAN.batch_runs(wildcards.scan, wildcards.bin)))


def continuation_dwell_periods():
    """The coexistence study's continuation step [periods], drawn in Fig. 11."""
    settings = PLAN.continuations.get("coexistence")
    return settings["periods_per_step"] if settings else 0


def continuation_runtime(wildcards):
    """Minutes for a sweep: its steps, each with a seed per replica at most."""
    sweep = PLAN.sweeps[(wildcards.study, wildcards.scan, wildcards.direction)]
    runs = len(sweep.points) * (1 + PLAN.study_replicas(wildcards.study))
    return math.ceil(rule_resources("continuation")["runtime_per_step"] * runs)


def sweep_inputs(wildcards):
    """A sweep seeded from its study's replicas reads their batches."""
    study = wildcards.study
    if not PLAN.continuations[study]["seeds"]:
        return []
    points = PLAN.sweeps[(study, wildcards.scan, wildcards.direction)].points
    return PLAN.batch_files("runs", points) + PLAN.batch_files("summaries", points)


def state_inputs(study):
    """What a study's state table reads: its batches' summaries and its sweeps'."""
    return PLAN.study_batches("summaries", study) + [
        s.file("summaries") for s in PLAN.study_sweeps(study)
    ]


def study_batches(stage, study):
    return PLAN.study_batches(stage, study)


def study_files(stage, study):
    return PLAN.study_files(stage, study)


def figure_inputs(wildcards):
    """A figure job's named inputs (granpipe.workflow.figures), damaged ones
    rebuilt first (rebuild_damaged)."""
    inputs = PLAN.figure_inputs(wildcards.figure)
    for paths in inputs.values():
        rebuild_damaged(paths)
    return inputs


DAMAGED_MARKERS = "results/.damaged/"
"""Where a damaged result's markers lie: DAMAGED_MARKERS + its path +
".<size>-<mtime_ns>.mark", one per damage found, each an input of the job that
makes the result (made by the job mark_damaged, simulate.smk)."""

_DAMAGE = {}


def rebuild_damaged(paths):
    """Marker inputs that have the job making a damaged result rerun in this very run.

    A result that a crash left empty or truncated (granpipe.workflow.integrity)
    gets a marker named after the damaged file's size and time among the
    inputs of the job that makes it: the job mark_damaged makes the marker
    first, so the job is planned (a dry run lists both and changes nothing)
    and reruns, its update() outputs replaced. The markers stay, and stay
    inputs, so that the job's input set is the same on the next call (a set
    that changed would rerun it); a later damage has a marker of its own.
    Every job that writes a netCDF result calls this on its own outputs
    (checked_outputs), so the damage is found wherever the file is read from.
    The main process reports it; `--touch` never marks a damaged file as done.
    """
    markers = []
    for path in [paths] if isinstance(paths, str) else paths:
        markers += _markers_of(path)
        if workflow.touch:
            continue
        if path not in _DAMAGE:
            _DAMAGE[path] = damaged_files(path)
            for file, why in _DAMAGE[path].items() if workflow.is_main_process else ():
                print(
                    f"granpipe: {file} is damaged ({why}): the job making {path} reruns",
                    file=sys.stderr,
                )
        if _DAMAGE[path]:
            found = os.stat(path)
            markers.append(
                f"{DAMAGED_MARKERS}{path}.{found.st_size}-{found.st_mtime_ns}.mark"
            )
    return sorted(set(markers))


def _markers_of(path):
    """The markers of the damages found earlier in the result at path."""
    folder = Path(DAMAGED_MARKERS, path).parent
    if not folder.is_dir():
        return []
    return [
        str(marker) for marker in sorted(folder.glob(f"{Path(path).name}.*-*.mark"))
    ]


def checked_outputs(*patterns):
    """An input function for a job that writes netCDF results: the markers of
    its own outputs (patterns of the rule's wildcards) that are damaged
    (rebuild_damaged), none for whole ones."""

    def inputs(wildcards):
        return rebuild_damaged([pattern.format(**wildcards) for pattern in patterns])

    return inputs


def remove_killed_writes():
    """Temporary files of writes whose writer is gone (granpipe.tempfiles):
    once per real run, in the main process (onstart)."""
    if workflow.touch:
        return
    for path in remove_stale_temporaries("results"):
        print(f"granpipe: removed {path}, left by a killed write", file=sys.stderr)
