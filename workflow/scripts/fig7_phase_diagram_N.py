"""Render Fig. 7 (phase diagram in N and Gamma) from its sweep."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig7_phase_diagram_N, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig7_phase_diagram_N.plot(open_rule_input(snakemake.input.sweep), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
