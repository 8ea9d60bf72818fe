"""Tabulate the states that a study's replicas and continuation sweeps end in."""

from pathlib import Path

from granpipe.analysis.states import aggregate_states
from granpipe.datasets import open_rule_input, write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

paths = list(snakemake.params.summaries)
for folder in snakemake.params.sweeps:
    paths += sorted(str(p) for p in (Path(folder) / "summaries").glob("*.nc"))
states = aggregate_states([open_rule_input(p) for p in paths], snakemake.params.min_state_periods)
write_netcdf(states, snakemake.output[0])
