"""Simulate and summarise one batch of runs (granpipe.batch.replica_batch)."""

from granpipe.batch import replica_batch
from granpipe.joblog import log_to

log_to(snakemake.log[0])

replica_batch(snakemake.params.runs, snakemake.output.runs, snakemake.output.summaries,
              snakemake.params.replicas, snakemake.params.analysis, snakemake.params.sources,
              snakemake.params.checkpoints)
