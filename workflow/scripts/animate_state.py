"""Render the clip of one of Fig. 2's states from its run's recorded trajectory."""

from granpipe.animation import animate
from granpipe.clips import within_recorded
from granpipe.datasets import open_dataset
from granpipe.joblog import log_to
from granpipe.report import clip_page, state_clip_numbers, write_text

log_to(snakemake.log[0])

periods = snakemake.params.periods
options = snakemake.params.options
summary = open_dataset(snakemake.params.summary)
run = open_dataset(snakemake.params.run)
periods = within_recorded(run, periods)
animate(run, snakemake.output.gif, window=periods, speed=options["speed"],
        fps=options["fps"], size=options["size"], progress=False)
text = state_clip_numbers(summary, periods)
write_text(snakemake.output.rst, text)
title = f"Gamma = {float(summary.attrs['Gamma']):g}, N = {summary.attrs['N']}, phi = {summary.attrs['phi']:g}"
write_text(snakemake.output.html, clip_page(snakemake.output.gif, title, text))
