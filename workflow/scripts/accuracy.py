"""Run the accuracy-vs-cost ladder (granpipe.accuracy) for Fig. 8."""

from granpipe.accuracy import accuracy_cost
from granpipe.datasets import write_netcdf
from granpipe.joblog import log_to

log_to(snakemake.log[0])

write_netcdf(accuracy_cost(**snakemake.params.options), snakemake.output[0])
