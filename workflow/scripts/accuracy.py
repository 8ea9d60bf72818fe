"""Run the accuracy-vs-cost ladder (granpipe.accuracy) for Fig. 8."""

import sys

from granpipe.accuracy import accuracy_cost
from granpipe.datasets import write_netcdf

sys.stderr = open(snakemake.log[0], "w")

write_netcdf(accuracy_cost(**snakemake.params.options), snakemake.output[0])
