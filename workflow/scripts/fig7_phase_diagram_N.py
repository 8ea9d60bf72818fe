"""Render Fig. 7 (phase diagram in N and Gamma) from its sweep."""

import sys

from granpipe.datasets import open_dataset
from granpipe.figures import fig7_phase_diagram_N, save

sys.stderr = open(snakemake.log[0], "w")

fig = fig7_phase_diagram_N.plot(open_dataset(snakemake.input.sweep), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
