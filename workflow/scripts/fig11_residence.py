"""Render Fig. 11 (mean residence time against Gamma, per level) from the occupation study."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig11_residence, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

fig = fig11_residence.plot(open_rule_input(snakemake.input.occupation), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
