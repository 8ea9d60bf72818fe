"""Render Fig. 8 (error versus wall-clock cost) from the accuracy ladder."""

import sys

from granpipe.datasets import open_dataset
from granpipe.figures import fig8_accuracy_cost, save

sys.stderr = open(snakemake.log[0], "w")

fig = fig8_accuracy_cost.plot(open_dataset(snakemake.input.ladder), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
