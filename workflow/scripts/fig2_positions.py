"""Render Fig. 2 (grain positions, one panel per Gamma) from the runs and their summaries."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig2_positions, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig2_positions.plot([open_rule_input(p) for p in snakemake.params.runs],
                          [open_rule_input(p) for p in snakemake.params.summaries],
                          **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
