"""Render Fig. 3 (collision phase versus Gamma, with fits) from the phase sweep and its fit."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig3_phase, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig3_phase.plot(open_rule_input(snakemake.input.sweep), open_rule_input(snakemake.input.fit),
                      **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
