"""Render Fig. 5 (chain energy versus Gamma) from its sweep."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig5_energy, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig5_energy.plot(open_rule_input(snakemake.input.sweep), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
