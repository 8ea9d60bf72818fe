"""Fit the mean collision phase against Gamma, per wall (Fig. 3's lines)."""

import sys

from granpipe.analysis import fit_phase_vs_gamma
from granpipe.datasets import open_dataset, write_netcdf

sys.stderr = open(snakemake.log[0], "w")

write_netcdf(fit_phase_vs_gamma(open_dataset(snakemake.input[0])), snakemake.output[0])
