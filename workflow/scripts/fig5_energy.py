"""Render Fig. 5 (chain energy versus Gamma) from its sweep."""

import sys

from granpipe.datasets import open_dataset
from granpipe.figures import fig5_energy, save

sys.stderr = open(snakemake.log[0], "w")

fig = fig5_energy.plot(open_dataset(snakemake.input.sweep), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
