"""Render Fig. 4 (collision close-ups) from its run."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig4_collisions, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

(run,) = snakemake.params.runs
fig = fig4_collisions.plot(open_rule_input(run), **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
