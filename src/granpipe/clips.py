"""The workflow's clip of a state switch: which run, which periods, and a
re-simulation that records them.

A switch period is known only once a run has been summarised, and the
replica and coexistence runs record no trajectory (it would cost every run
its samples for the one clip). So the clip is made in three steps:

* :func:`find_switch` picks the switch, deterministically: the first switch
  between steady states of the first run, in the order given (the study's
  replica files, point by point), that has one. A study none of whose runs
  switches falls back to the end of the longest start-up transient, where a
  run settles into its state, and says so (``kind``); where no run has a
  transient either, to the first recorded periods of the first run;
* :func:`clip_window` puts [first, last] periods around it, inside the
  run's recorded part;
* :func:`resimulate` runs the same scene again (runs are deterministic given
  scene and start: granpipe.starts) with a trajectory window on the clip,
  and :func:`compare_runs` checks that it is the original.

The re-simulation is the original run, bit for bit: observing never steers
the integrators (the event integrator reads its samples off the flights,
steps and closed-form pairs it takes anyway, granpipe.kernels.samples;
tests/test_observation.py), so the clip shows the switch the study found.
The comparison still checks every per-period variable and reports the first
period that differs, the largest relative deviation of the energies in the
clip and whether the impact counts are the same there: a difference would be
a bug, and the caption would say so rather than hide it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Iterable

import numpy as np
import xarray as xr

from granpipe import run_states
from granpipe.analysis.summary import scene_of

SWITCH = "switch"
TRANSIENT_END = "transient end"
NO_SWITCH = "no switch"


class ClipError(ValueError):
    """No clip can be made as asked; the message says why."""


@dataclass(frozen=True)
class SwitchChoice:
    """The switch a clip shows: in ``run`` (summary ``summary``), at ``period``
    (the first period of the new state), from one state label to another."""

    run: str
    summary: str
    period: int
    from_state: str
    to_state: str
    kind: str          # SWITCH; TRANSIENT_END where no run switches; NO_SWITCH where none has a transient either

    def to_dict(self) -> dict:
        return asdict(self)


def find_switch(runs: Iterable[tuple[str, str, xr.Dataset]]) -> SwitchChoice:
    """The clip's switch among ``(run path, summary path, summary)`` in order
    (module docstring); ClipError if there are no runs."""
    runs = list(runs)
    if not runs:
        raise ClipError("no runs to choose a switch from: the study has no points")
    for run, summary_path, summary in runs:
        pairs = run_states.switches(run_states.state_rows(summary))
        if pairs:
            a, b = pairs[0]
            return SwitchChoice(run, summary_path, b.start, a.label(), b.label(), SWITCH)
    # no switch: the latest end of a transient; ties go to the earliest run. A
    # transient that ends where the recording starts (the unrecorded periods
    # are always one) shows no settling.
    ends = [int(summary["transient_end_period"]) for _, _, summary in runs]
    k = int(np.argmax(ends))
    run, summary_path, summary = runs[k]
    after = run_states.state_at(run_states.state_rows(summary), ends[k])
    if ends[k] <= scene_of(summary).integration.transient_periods:
        return SwitchChoice(run, summary_path, ends[k], after.label(), after.label(), NO_SWITCH)
    return SwitchChoice(run, summary_path, ends[k], "transient", after.label(), TRANSIENT_END)


def clip_window(period: int, before: float, after: float, first_allowed: float,
                periods: int) -> tuple[float, float]:
    """[first, last] periods around ``period``, shifted to lie inside
    [first_allowed, periods]: a run records trajectories only after its
    ``integration.transient_periods`` (granpipe.kernels.recorders)."""
    if not (before >= 0 and after >= 0 and before + after > 0):
        raise ClipError(f"periods_before = {before!r}, periods_after = {after!r}: each >= 0, "
                        f"and not both 0")
    length = min(before + after, float(periods - first_allowed))
    first = min(max(period - before, first_allowed), periods - length)
    return first, first + length


def clip_scene(run: xr.Dataset, window: tuple[float, float], interval_s: float):
    """The run's scene with one trajectory window, ``window`` in periods (the
    window is widened to whole periods)."""
    first, last = math.floor(window[0]), math.ceil(window[1])
    return scene_of(run).replace(observables={"trajectory_windows": [[first, last]],
                                              "trajectory_interval_s": float(interval_s)})


def resimulate(run: xr.Dataset, window: tuple[float, float], interval_s: float) -> xr.Dataset:
    """The run again, with a trajectory over ``window``; its attributes kept."""
    from granpipe.simulate import simulate

    again = simulate(clip_scene(run, window, interval_s), progress=False)
    for name, value in run.attrs.items():
        again.attrs.setdefault(name, value)
    return again


def per_period_variables(run: xr.Dataset) -> list[str]:
    return [name for name, var in run.data_vars.items() if "period" in var.dims]


@dataclass(frozen=True)
class Comparison:
    """How a re-simulation matches its original (module docstring)."""

    first_differing_period: int | None   # None: identical in every per-period variable
    identical_before: int                # every per-period variable is bit-identical before this period
    clip_energy_max_relative_deviation: float
    clip_impact_counts_equal: bool
    variables: tuple[str, ...]

    def to_dict(self) -> dict:
        return asdict(self)


def compare_runs(original: xr.Dataset, again: xr.Dataset, window: tuple[float, float]) -> Comparison:
    """Compare every per-period variable of ``original`` with ``again``."""
    names = per_period_variables(original)
    missing = [name for name in names if name not in again]
    if missing or original.sizes["period"] != again.sizes["period"]:
        raise ClipError(f"the re-simulation lacks {missing or 'periods'}: not the same scene")
    periods = original.sizes["period"]
    differs = np.zeros(periods, dtype=bool)
    for name in names:
        a, b = original[name].values, again[name].values
        same = (a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == "f" else a == b
        differs |= ~same.reshape(periods, -1).all(axis=1)
    first = int(np.argmax(differs)) if differs.any() else None
    lo, hi = math.floor(window[0]), min(math.ceil(window[1]), periods)
    energy = [name for name in ("kinetic_energy", "elastic_energy") if name in names]
    deviation = 0.0
    for name in energy:
        a, b = original[name].values[lo:hi], again[name].values[lo:hi]
        scale = np.maximum(np.abs(a), np.finfo(float).tiny)
        deviation = max(deviation, float(np.max(np.abs(a - b) / scale)))
    counts_equal = ("impact_count" not in names
                    or bool(np.array_equal(original["impact_count"].values[lo:hi],
                                           again["impact_count"].values[lo:hi])))
    return Comparison(first, periods if first is None else first, deviation, counts_equal, tuple(names))


def within_recorded(run: xr.Dataset, window: tuple[float, float]) -> tuple[float, float]:
    """``window`` [periods] cut to the recorded stretch that holds its start:
    a window of [995, 1000] ends at the last sample, one interval before 1000."""
    from granpipe.animation import recorded_windows

    first, last = (float(w) for w in window)
    for a, b in recorded_windows(run):
        if a - 1e-9 <= first <= b:
            return max(first, a), min(last, b)
    raise ClipError(f"window [{first:g}, {last:g}] periods: no recorded trajectory holds its start")
