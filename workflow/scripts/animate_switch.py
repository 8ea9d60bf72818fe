"""Choose a state switch among a study's runs, simulate that run again with a
trajectory around the switch, and render the clip (granpipe.clips)."""

import json
import sys

from granpipe.analysis.summary import scene_of
from granpipe.animation import animate
from granpipe.clips import clip_window, compare_runs, find_switch, resimulate, within_recorded
from granpipe.datasets import open_dataset
from granpipe.joblog import log_to
from granpipe.report import clip_page, switch_clip_numbers, write_text

log_to(snakemake.log[0])

settings = snakemake.params.switch
options = snakemake.params.options
runs = zip(snakemake.params.runs, snakemake.params.summaries,
           (open_dataset(path) for path in snakemake.params.summaries))
choice = find_switch(runs)
original = open_dataset(choice.run)
window = clip_window(choice.period, settings["periods_before"], settings["periods_after"],
                     scene_of(original).integration.transient_periods, original.sizes["period"])
print(f"clip: {choice}, periods {window}", file=sys.stderr)
again = resimulate(original, window, settings["trajectory_interval_s"])
window = within_recorded(again, window)   # a window to the run's end stops at its last sample
comparison = compare_runs(original, again, window)
print(f"re-simulation: {comparison}", file=sys.stderr)
animate(again, snakemake.output.gif, window=window, speed=options["speed"], fps=options["fps"],
        size=options["size"], progress=False)
text = switch_clip_numbers(choice.to_dict(), comparison.to_dict(), window)
write_text(snakemake.output.rst, text)
write_text(snakemake.output.choice, json.dumps(
    {"switch": choice.to_dict(), "window_periods": list(window), "comparison": comparison.to_dict()}, indent=1))
title = (f"A state switch: Gamma = {float(original.attrs['Gamma']):g}, N = {original.attrs['N']}, "
         f"phi = {original.attrs['phi']:g}, replica {original.attrs.get('replica', 0)}")
write_text(snakemake.output.html, clip_page(snakemake.output.gif, title, text))
