"""Simulate one batch of runs without summaries (granpipe.batch.replica_batch, runs only)."""

from granpipe.batch import replica_batch
from granpipe.joblog import log_to

log_to(snakemake.log[0])

replica_batch(snakemake.params.runs, snakemake.output.runs, None, snakemake.params.replicas, None,
              snakemake.params.sources, snakemake.params.checkpoints)
