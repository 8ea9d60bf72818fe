"""Sweep aggregation: per-run summaries stacked on the coordinates Gamma, phi, N, f.

:func:`aggregate` keeps every summary variable that has no ``state`` or
``segment`` dimension (those differ in length from run to run) and prepends
the dimensions (Gamma, phi, N, f) to the registered ones. A combination no
summary supplies is NaN, never zero: integer and boolean variables become
floating point for that, and string variables (``mode``, ``final_state_mode``)
are the empty string there. CF attributes come from the registry, as for any
granpipe dataset.

:func:`final_state_view` reads a window variable of a sweep with the final
state's value wherever the window spans a state switch: what a figure shows.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np
import xarray as xr

from granpipe.variables import make_dataset

SWEEP_DIMS = ("Gamma", "phi", "N", "f")

FINAL_STATE_OF = {name: f"final_state_{name}" for name in (
    "n_resonant", "mode", "mode_index", "mean_impact_phase", "impact_phase_resultant",
    "impact_phase_lag", "E_t", "E_t_over_N2", "master_energy", "E_t_over_nE1")}
"""Window variable -> the summary scalar of the state the window ended in."""


def final_state_shown(sweep: xr.Dataset) -> xr.DataArray:
    """True where the analysis window spans a state switch and ended in a
    steady state: there a window value mixes states, and the final state's is
    the one to show. False where no summary supplies the point."""
    return (sweep["window_spans_switch"] == 1) & (sweep["final_state_n_resonant"] >= 0)


def final_state_view(sweep: xr.Dataset, name: str) -> xr.DataArray:
    """``sweep[name]``, with the final state's value where
    :func:`final_state_shown`; the window value elsewhere. A sweep without
    the switch variables (one built by hand) has nothing to substitute and is
    read as it is."""
    needed = ("window_spans_switch", "final_state_n_resonant", FINAL_STATE_OF[name])
    if not all(var in sweep for var in needed):
        return sweep[name]
    values = xr.where(final_state_shown(sweep), sweep[FINAL_STATE_OF[name]], sweep[name], keep_attrs=True)
    values.attrs = dict(sweep[name].attrs)
    values.attrs["description"] = ("window value; where the window spans a state switch, "
                                   "the value of the state it ended in")
    return values.rename(name)


def point_of(ds: xr.Dataset) -> tuple[float, float, int, float]:
    """(Gamma, phi, N, f) of a run or summary, from its attributes: its place on a sweep grid."""
    a = ds.attrs
    return float(a["Gamma"]), float(a["phi"]), int(a["N"]), float(a["f"])


def grid_axes(points: Iterable[tuple]) -> dict[str, np.ndarray]:
    """The sorted distinct values of each of :data:`SWEEP_DIMS` over ``points`` (Gamma, phi, N, f)."""
    points = list(points)
    return {dim: np.unique([p[i] for p in points]) for i, dim in enumerate(SWEEP_DIMS)}


def grid_index(axes: dict[str, np.ndarray], point: tuple) -> tuple[int, ...]:
    """The index of ``point`` on the grid of :func:`grid_axes`."""
    return tuple(int(np.searchsorted(axes[dim], point[i])) for i, dim in enumerate(SWEEP_DIMS))


def _per_run_variables(summary: xr.Dataset) -> list[str]:
    return [name for name, var in summary.data_vars.items()
            if not {"state", "segment"} & set(var.dims)]


def aggregate(summaries: list[xr.Dataset]) -> xr.Dataset:
    """One dataset indexed by Gamma, phi, N, f from summaries of
    :func:`granpipe.analysis.summarize_run`; two summaries at the same point
    raise ValueError."""
    if not summaries:
        raise ValueError("aggregate needs at least one summary")
    points = [point_of(s) for s in summaries]
    if len(set(points)) != len(points):
        seen = sorted(p for p in set(points) if points.count(p) > 1)
        raise ValueError(f"several summaries share the sweep point (Gamma, phi, N, f) = {seen[0]}")
    axes = grid_axes(points)
    index = [grid_index(axes, p) for p in points]
    grid = tuple(len(axes[dim]) for dim in SWEEP_DIMS)
    template = summaries[0]
    data_vars = {}
    for name in _per_run_variables(template):
        var = template[name]
        is_text = var.dtype.kind in "US"
        values = np.full(grid + var.shape, "" if is_text else np.nan,
                         dtype=object if is_text else float)
        for summary, at in zip(summaries, index):
            values[at] = summary[name].values
        if is_text:
            values = values.astype(str)
        data_vars[name] = values
    coords = {dim: axes[dim] for dim in SWEEP_DIMS}
    for name in ("wall", "contact_kind"):
        coords[name] = template[name].values
    return make_dataset(data_vars, coords, leading_dims=SWEEP_DIMS, attrs={
        "title": "granpipe sweep summary",
        "scenes": "[" + ",".join(s.attrs["scene"] for s in summaries) + "]",
        "analysis_window": list(template.attrs["analysis_window"]),
        "energy_window": list(template.attrs["energy_window"]),
    })
