"""Render Fig. 3 (collision phase versus Gamma, with fits) from the phase sweep and its fit."""

import sys

from granpipe.datasets import open_dataset
from granpipe.figures import fig3_phase, save

sys.stderr = open(snakemake.log[0], "w")

fig = fig3_phase.plot(open_dataset(snakemake.input.sweep), open_dataset(snakemake.input.fit),
                      **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
