"""Render Fig. 7 (phase diagram in N and Gamma) from its state table, and the long runs
on its grid beside it where the config has them (the input ``occupation``)."""

from granpipe.datasets import open_rule_input
from granpipe.figures import fig7_phase_diagram_N, save
from granpipe.joblog import log_to

log_to(snakemake.log[0])

occupation = open_rule_input(snakemake.input.occupation) if "occupation" in snakemake.input.keys() else None
fig = fig7_phase_diagram_N.plot(open_rule_input(snakemake.input.states), occupation=occupation,
                                **snakemake.params.options)
save(fig, snakemake.output.pdf, snakemake.output.png)
