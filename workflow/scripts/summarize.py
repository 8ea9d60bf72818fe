"""Summarize each run of a batch (granpipe.analysis.summarize_run): one netCDF per point."""

from pathlib import Path

from granpipe.analysis import summarize_run
from granpipe.datasets import open_rule_input, write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

runs, summaries = Path(snakemake.input[0]), Path(snakemake.output[0])
for run in sorted(runs.glob("*.nc")):
    summary = summarize_run(open_rule_input(run), window=tuple(snakemake.params.window),
                            energy_window=tuple(snakemake.params.energy_window))
    write_netcdf(summary, summaries / run.name)
