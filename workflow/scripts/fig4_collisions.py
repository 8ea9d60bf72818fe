"""Render Fig. 4 (collision close-ups) from its run."""

import sys

from granpipe.datasets import open_dataset
from granpipe.figures import fig4_collisions, save

sys.stderr = open(snakemake.log[0], "w")

(run,) = snakemake.params.runs
fig = fig4_collisions.plot(open_dataset(run), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
