"""Render Fig. 8 (error versus wall-clock cost) from the accuracy ladder."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig8_accuracy_cost, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig8_accuracy_cost.plot(open_rule_input(snakemake.input.ladder), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
