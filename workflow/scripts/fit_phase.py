"""Fit the mean collision phase against Gamma, per wall (Fig. 3's lines)."""

from granpipe.analysis import fit_phase_vs_gamma
from granpipe.datasets import open_rule_input, write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

write_netcdf(fit_phase_vs_gamma(open_rule_input(snakemake.input[0])), snakemake.output[0])
