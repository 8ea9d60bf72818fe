"""Write the numbers of a figure's caption (granpipe.report) from its datasets."""

from granpipe.datasets import open_dataset
from granpipe.joblog import log_to
from granpipe.report import FIGURE_NUMBERS, write_text

log_to(snakemake.log[0])

datasets = [open_dataset(path) for path in snakemake.params.datasets]
write_text(snakemake.output[0], FIGURE_NUMBERS[snakemake.wildcards.figure](*datasets))
