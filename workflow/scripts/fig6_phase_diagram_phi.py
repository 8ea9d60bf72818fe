"""Render Fig. 6 (phase diagram in phi and Gamma) from its sweep."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig6_phase_diagram_phi, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig6_phase_diagram_phi.plot(open_rule_input(snakemake.input.sweep), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
