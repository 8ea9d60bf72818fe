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


def _fits_width(fig: Figure, artist, renderer) -> bool:
    """Whether an artist is narrower than the figure, less a margin of 2 % a side."""
    return artist.get_window_extent(renderer).width <= 0.96 * fig.bbox.width


def legend_below(fig: Figure, handles, max_ncols: int = 5, fontsize: float = 6.5):
    """A figure legend under the panels, in as many columns (at most ``max_ncols``)
    as fit the figure's width: one panel's figure is narrower than five entries
    side by side (a cut legend, tests/test_figures_occupation.py)."""
    renderer = fig.canvas.get_renderer()
    for ncols in range(min(len(handles), max_ncols), 0, -1):
        legend = fig.legend(handles=handles, loc="outside lower center", ncols=ncols, fontsize=fontsize)
        if ncols == 1 or _fits_width(fig, legend, renderer):
            return legend
        legend.remove()


def title_to_width(fig: Figure, subject: str, setting: str):
    """``fig.suptitle`` of "subject, setting" on one line if it fits the figure's
    width, else with the setting (the parameters held fixed) on a second line."""
    title = fig.suptitle(f"{subject}, {setting}")
    if not _fits_width(fig, title, fig.canvas.get_renderer()):
        title = fig.suptitle(f"{subject},\n{setting}")
    return title


def save(fig: Figure, pdf: str | Path, png: str | Path) -> None:
    """Both files of a figure, each written atomically (granpipe.tempfiles.atomic)."""
    for path, kind in ((pdf, "pdf"), (png, "png")):
        with atomic(path) as tmp:
            fig.savefig(tmp, format=kind)
    plt.close(fig)
