"""Aggregate a study's run summaries into one sweep on (Gamma, phi, N, f)."""

from granpipe.analysis import aggregate
from granpipe.datasets import open_rule_inputs, write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

write_netcdf(aggregate(open_rule_inputs(snakemake.params.summaries)), snakemake.output[0])
