"""The Snakemake workflow's logic, as plain functions (workflow/rules/common.smk
is the glue that calls them: config in, names out).

=================  ============================================================
config             schema validation, axes and ranges, limits, window checks
plan               points, studies, observable merging, scenes, batches, files
figures            the figures: what each one reads and its caption quotes
limits             every count held to its limit, counted, never listed
memory             every run's memory estimate held to its job's mem_mb
sources            hashes of the package sources each stage computes with
integrity          a cheap test that a result file is whole
=================  ============================================================

All of it runs in Snakemake's parse step or while the DAG is built, on every
``snakemake`` call and in every cluster job: it imports neither numpy nor
xarray nor numba.
"""

from granpipe.workflow.config import POINTS_PER_STUDY_LIMIT, ConfigError, validate_schema
from granpipe.workflow.integrity import damaged_files
from granpipe.workflow.figures import FIGURES
from granpipe.workflow.plan import DIRECTIONS, STATES_STUDIES, SWEEP_STUDIES, Plan, Point, checkpoint_folder
from granpipe.workflow.sources import figure_hash, stage_hashes

__all__ = ["ConfigError", "DIRECTIONS", "FIGURES", "POINTS_PER_STUDY_LIMIT", "Plan", "Point", "STATES_STUDIES", "SWEEP_STUDIES",
           "checkpoint_folder", "damaged_files", "figure_hash", "stage_hashes", "validate_schema"]
