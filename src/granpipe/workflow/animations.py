"""Which animations the workflow renders, from the config's ``animations``
section (optional: a config without it renders none): names, files and the
checks made at parse time.

* one clip of each point of ``animations.states.study`` (Fig. 2's states),
  from replica 0's recorded trajectory over ``animations.states.periods``;
* one clip of a state switch among the runs of ``animations.switch.study``
  (granpipe.clips), re-simulated with a trajectory around the switch.

Files (each clip a GIF, the page that shows it in the report, and its
caption's numbers):

===========================================  ==================================
results/animations/<study>_G<Gamma>.gif      a state of the states study
results/animations/switch.gif                the switch
results/animations/<clip>.html               the page of a clip (report)
results/animations/<clip>.rst                its caption's numbers
results/animations/switch.json               the switch chosen, and how the
                                             re-simulation matches the original
===========================================  ==================================
"""

from __future__ import annotations

import math
from typing import Mapping

from granpipe.workflow.config import ConfigError
from granpipe.workflow.plan import Plan, Point

FOLDER = "results/animations"
SWITCH_CLIP = "switch"


def state_clips(plan: Plan, animations: Mapping | None) -> dict[str, Point]:
    """{clip name: point} for the states study, in the study's order."""
    if not animations:
        return {}
    study = animations["states"]["study"]
    return {f"{study}_G{point.Gamma:g}": point for point in plan.study_points[study]}


def clip_names(plan: Plan, animations: Mapping | None) -> list[str]:
    return [*state_clips(plan, animations), SWITCH_CLIP] if animations else []


def targets(plan: Plan, animations: Mapping | None) -> list[str]:
    """Every clip, its page and its caption numbers."""
    return [f"{FOLDER}/{name}.{ext}" for name in clip_names(plan, animations) for ext in ("gif", "html", "rst")]


def check_animations(config: Mapping, plan: Plan) -> None:
    """The studies exist, the states' window lies in what their study records,
    and no clip needs more frames or trajectory samples than allowed (counted)."""
    animations = config.get("animations")
    if not animations:
        return
    for part in ("states", "switch"):
        study = animations[part]["study"]
        if study not in plan.study_points:
            raise ConfigError(f"animations.{part}.study = {study!r}: not a study of the config "
                              f"({', '.join(sorted(plan.study_points))})")
    study = animations["states"]["study"]
    first, last = animations["states"]["periods"]
    recorded = config["studies"][study].get("observables", {}).get("trajectory_windows", [])
    if not any(a <= first < last <= b for a, b in recorded):
        raise ConfigError(f"animations.states.periods = [{first:g}, {last:g}]: must lie inside a "
                          f"trajectory window of studies.{study}.observables.trajectory_windows "
                          f"({recorded or 'none recorded'}), with first < last")
    check_clip_counts(animations, plan)


def check_clip_counts(animations: Mapping, plan: Plan) -> None:
    """Frames of each clip within granpipe.counts.MAX_FRAMES, and the switch's
    re-simulated window within its scene's observables.trajectory_capacity."""
    from granpipe.counts import MAX_FRAMES, frame_count

    speed, fps = animations["speed"], animations["fps"]
    first, last = animations["states"]["periods"]
    switch = animations["switch"]
    points = plan.study_points[switch["study"]]
    # the clip is cut to the run (granpipe.clips.clip_window) and widened to whole periods
    length = min(switch["periods_before"] + switch["periods_after"],
                 max(plan.scenes[p]["integration"]["periods"] for p in points))
    for where, periods in (("animations.states.periods", last - first),
                           ("animations.switch.periods_before + periods_after", length)):
        frames = frame_count(0.0, periods, speed, fps)
        if frames > MAX_FRAMES:
            raise ConfigError(f"{where}: {periods:g} periods at speed = {speed:g} periods/s and fps = {fps:g} "
                              f"make {frames} frames, more than {MAX_FRAMES} (granpipe.counts.MAX_FRAMES)")
    interval = switch["trajectory_interval_s"]
    for point in points:
        capacity = plan.scenes[point]["observables"]["trajectory_capacity"]
        samples = (math.ceil(length) + 1) / point.f / interval + 2
        if samples > capacity:
            raise ConfigError(
                f"animations.switch.trajectory_interval_s = {interval:g}: a clip of {length:g} periods at "
                f"f = {point.f:g} Hz needs {samples:.6g} samples, more than the scene's "
                f"observables.trajectory_capacity = {capacity} (studies.{switch['study']})")
