"""Fig. 10 (ours): the long-run occupation of each resonance level against Gamma,
one panel per chain length N.

Stacked areas: the fraction of the analysed time (all runs of a point
together, after their start-up transient) spent in level n = 0 (disordered),
I, II, ... from the bottom up; the white gap on top is the unresolved time
(blocks that straddle a jump). Grey bands on each boundary between two
levels: the 95 % interval of the summed occupation below it, from the block
bootstrap over runs and time (granpipe.analysis.occupation). Black dots: the
time-averaged level n over the resolved time, read on the right axis. Crosses: the
paper's protocol, the level that one run from the paper's start is in at
period 1000, drawn in the middle of that level's share.
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from granpipe.figures import legend_below, new_figure, roman, title_to_width
from granpipe.wording import plural

BAND = {"color": "k", "alpha": 0.3, "lw": 0}
MIN_WIDTH_IN = 4.8
"""Width of a figure of one panel [in]: its title on two lines and its legend in
two columns fit it (2.7 in, a panel's width, fit neither)."""


def level_colours(n_levels: int) -> list:
    """Level 0 (disordered) pale red, then a sequential map from dark to light."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return ["#f4cccc"] + [cmap(0.15 + 0.8 * k / max(n_levels - 2, 1)) for k in range(n_levels - 1)]


def panel_arrays(occ, at) -> dict[str, np.ndarray]:
    """(Gamma,) and (Gamma, level) arrays of one panel, on the Gammas simulated at ``at``."""
    one = occ.sel(at)
    n_grains = int(at["N"])
    levels = slice(0, n_grains + 1)
    occupation = one["occupation"].transpose("Gamma", "level").values[:, levels]
    simulated = np.isfinite(occupation).all(axis=1)
    return {"Gamma": one["Gamma"].values[simulated],
            "occupation": occupation[simulated],
            "cumulative_low": one["occupation_cumulative_low"].transpose("Gamma", "level").values[simulated, levels],
            "cumulative_high": one["occupation_cumulative_high"].transpose("Gamma", "level").values[simulated, levels],
            "mean_level": one["mean_level"].values[simulated],
            "paper_level": one["paper_protocol_level"].values[simulated]}


def paper_marks(a) -> tuple[np.ndarray, np.ndarray]:
    """(Gamma, y) of the paper's protocol: the middle of the stacked share of its level."""
    cum = np.cumsum(a["occupation"], axis=1)
    below = np.c_[np.zeros(len(cum)), cum[:, :-1]]
    level = a["paper_level"]
    ok = np.isfinite(level) & (level >= 0)
    rows = np.flatnonzero(ok)
    n = level[ok].astype(int)
    return a["Gamma"][ok], (below[rows, n] + cum[rows, n]) / 2.0


def draw_panel(ax, a, n_grains: int, colours) -> None:
    gamma = a["Gamma"]
    cum = np.cumsum(a["occupation"], axis=1)
    below = np.zeros(len(gamma))
    for n in range(n_grains + 1):
        ax.fill_between(gamma, below, cum[:, n], color=colours[n], lw=0, step=None)
        below = cum[:, n]
    for n in range(n_grains):
        ax.fill_between(gamma, a["cumulative_low"][:, n], a["cumulative_high"][:, n], **BAND)
    ax.plot(gamma, a["mean_level"] / n_grains, "o", color="k", ms=2.5, zorder=4)
    ax.plot(*paper_marks(a), "x", color="tab:red", ms=5, mew=1.2, zorder=5)
    ax.set_xlim(gamma.min() - 0.3, gamma.max() + 0.3)
    ax.set_ylim(0.0, 1.02)


def plot(occ):
    """``occ``: granpipe.analysis.occupation.occupation_dataset over Gamma and N at one (phi, f)."""
    phi, f = (float(occ[dim].values[0]) for dim in ("phi", "f"))
    sizes = [int(n) for n in occ["N"].values]
    fig, axes = new_figure(max(2.7 * len(sizes), MIN_WIDTH_IN), 3.4, ncols=len(sizes), squeeze=False, sharey=True)
    n_levels = occ.sizes["level"]
    colours = level_colours(n_levels)
    for ax, n_grains in zip(axes[0], sizes):
        at = {"phi": phi, "N": n_grains, "f": f}
        draw_panel(ax, panel_arrays(occ, at), n_grains, colours)
        runs = np.nanmax(occ["runs"].sel(at).values)
        periods = np.nanmax(occ["run_periods"].sel(at).values)
        ax.set_title(f"N = {n_grains} ({plural(runs, 'run')} of {int(periods)} periods)",
                     fontsize=8)
        ax.set_xlabel(r"$\Gamma = A(2\pi f)^2/g$")
        right = ax.secondary_yaxis("right", functions=(lambda y, n=n_grains: y * n, lambda y, n=n_grains: y / n))
        right.set_ticks(range(n_grains + 1))
    axes[0, 0].set_ylabel("fraction of the time\nin each level")
    handles = [Patch(color=colours[n], label=f"n = {roman(n)}" + (" (disordered)" if n == 0 else ""))
               for n in range(n_levels)]
    handles += [Patch(**BAND, label="95 % interval (block bootstrap)"),
                Line2D([], [], ls="", marker="o", color="k", ms=2.5, label="mean level (right axis: n)"),
                Line2D([], [], ls="", marker="x", color="tab:red", label="paper's protocol: one start, period 1000")]
    legend_below(fig, handles)
    title_to_width(fig, "Long-run occupation of each resonance level", f"$\\phi$ = {phi:g}, f = {f:g} Hz")
    return fig
