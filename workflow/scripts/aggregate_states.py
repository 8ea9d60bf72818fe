"""Tabulate the states that a study's replicas and continuation sweeps end in."""

from granpipe.analysis.states import aggregate_states
from granpipe.batchfile import load_batch, run_views
from granpipe.datasets import open_rule_inputs, write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

# views, not Datasets: a state table reads a few variables of thousands of runs
summaries = open_rule_inputs(snakemake.params.summaries, views=True)
for path in snakemake.params.sweeps:
    summaries += run_views(load_batch(path))
write_netcdf(aggregate_states(summaries, snakemake.params.min_state_periods), snakemake.output[0])
