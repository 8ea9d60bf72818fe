"""One continuation sweep (granpipe.batch.continuation_sweep)."""

from granpipe.batch import continuation_sweep
from granpipe.joblog import log_to

log_to(snakemake.log[0])

continuation_sweep(snakemake.params.steps, snakemake.wildcards.direction, snakemake.params.continuation,
                   snakemake.output.runs, snakemake.output.summaries, snakemake.params.min_state_periods,
                   snakemake.params.sources, snakemake.params.checkpoints)
