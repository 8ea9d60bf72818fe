"""Render Fig. 10 (time in each level against Gamma, per N) from the occupation study."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig10_occupation, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig10_occupation.plot(open_rule_input(snakemake.input.occupation), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
