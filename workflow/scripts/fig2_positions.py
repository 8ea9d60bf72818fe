"""Render Fig. 2 (grain positions, one panel per Gamma) from the runs and their summaries."""

import sys

from granpipe.datasets import open_dataset
from granpipe.figures import fig2_positions, save

sys.stderr = open(snakemake.log[0], "w")

fig = fig2_positions.plot([open_dataset(p) for p in snakemake.params.runs],
                          [open_dataset(p) for p in snakemake.params.summaries],
                          **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
