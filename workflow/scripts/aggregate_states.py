"""Tabulate the states that a study's replicas and continuation sweeps end in."""

from granpipe.analysis.states import STATE_VARIABLES, aggregate_states
from granpipe.batchfile import load_batch, unpack_all
from granpipe.datasets import open_rule_inputs, write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

summaries = open_rule_inputs(snakemake.params.summaries, STATE_VARIABLES)
for path in snakemake.params.sweeps:
    summaries += list(unpack_all(load_batch(path), STATE_VARIABLES).values())
write_netcdf(aggregate_states(summaries, snakemake.params.min_state_periods), snakemake.output[0])
