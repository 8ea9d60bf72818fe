"""Render Fig. 9 (hysteresis along the continuation sweeps) from its state table."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig9_hysteresis, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig9_hysteresis.plot(open_rule_input(snakemake.input.states), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
