"""Figures of the study (SPEC section 4), one module per figure.

Each module has a ``plot`` function: datasets read from disk in, a matplotlib
Figure out, no file or simulation work. :func:`save` writes a figure as PDF
and PNG; the workflow's ``matplotlibrc`` sets the backend and the sizes.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from granpipe.analysis.modes import mode_name
from granpipe.scene import Scene
from granpipe.tempfiles import atomic

SWITCH_LABEL = "window spans a state switch: final state shown"
"""Legend entry of the points drawn hollow (or cells hatched): their values
are those of the state the analysis window ended in
(granpipe.analysis.sweep.final_state_view)."""

_ROMAN = (("X", 10), ("IX", 9), ("V", 5), ("IV", 4), ("I", 1))


def roman(n: int) -> str:
    """Mode label of n resonant grains: 0, I, II, III, ... (the paper's)."""
    if n == 0:
        return "0"
    out = ""
    for symbol, value in _ROMAN:
        while n >= value:
            out += symbol
            n -= value
    return out


def mode_label(n: int, n_grains: int) -> str:
    """'0 (NRM)', 'II (PRM)', 'V (CRM)'."""
    return f"{roman(n)} ({mode_name(n, n_grains)})"


def run_scene(ds) -> Scene:
    """The scene stored in a run's or summary's attributes."""
    return Scene.from_dict(json.loads(ds.attrs["scene"]))


def sweep_scene(sweep) -> Scene:
    """The first scene of a sweep; its material and grain size hold for all points."""
    return Scene.from_dict(json.loads(sweep.attrs["scenes"])[0])


def new_figure(width_in: float, height_in: float, **subplots) -> tuple[Figure, object]:
    fig, axes = plt.subplots(figsize=(width_in, height_in), layout="constrained", **subplots)
    return fig, axes


def save(fig: Figure, pdf: str | Path, png: str | Path) -> None:
    """Both files of a figure, each written atomically (granpipe.tempfiles.atomic)."""
    for path, kind in ((pdf, "pdf"), (png, "png")):
        with atomic(path) as tmp:
            fig.savefig(tmp, format=kind)
    plt.close(fig)
