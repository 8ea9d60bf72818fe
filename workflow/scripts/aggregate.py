"""Aggregate a study's run summaries into one sweep on (Gamma, phi, N, f)."""

import sys

from granpipe.analysis import aggregate
from granpipe.datasets import open_dataset, write_netcdf

sys.stderr = open(snakemake.log[0], "w")

write_netcdf(aggregate([open_dataset(path) for path in snakemake.params.summaries]), snakemake.output[0])
