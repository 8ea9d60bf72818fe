"""Read a study's long runs as levels (`occupation: true`): results/sweeps/<study>.nc."""

from granpipe.analysis.occupation import occupation_from_references
from granpipe.datasets import write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

settings = snakemake.params.settings
occupation = occupation_from_references(
    snakemake.params.runs, draws=settings["bootstrap_draws"], seed=settings["seed"],
    block_periods=settings["block_periods"], skip_periods=settings["skip_periods"],
    attrs={"continuation_dwell_periods": snakemake.params.continuation_dwell_periods})
write_netcdf(occupation, snakemake.output[0])
