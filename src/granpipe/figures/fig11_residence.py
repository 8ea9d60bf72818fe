"""Fig. 11 (ours): the mean residence time in each resonance level against Gamma,
on a log scale, one panel per chain length N.

Points: the exponential maximum-likelihood residence with censoring (time in
the level over the exits seen), bars its exact 95 % interval
(granpipe.analysis.occupation). Up triangles: levels occupied but never left
in any run, drawn at the one-sided 95 % lower bound on the lifetime, T / ln 20.
Horizontal lines: the length of one run (solid), beyond which a residence
cannot be seen ending within a run, and the dwell of one continuation step
(dashed), which the hysteresis sweeps hold each Gamma for: states that live
longer than a step are followed by the sweep, shorter ones hop within it.
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D

from granpipe.figures import legend_below, new_figure, roman, title_to_width
from granpipe.figures.fig10_occupation import MIN_WIDTH_IN, level_colours

CONTINUATION_DWELL_PERIODS = 300
"""The continuation step of the coexistence study, drawn unless the dataset says otherwise
(attribute ``continuation_dwell_periods``)."""


def level_points(occ, at, n: int) -> dict[str, np.ndarray]:
    """One level's residences along Gamma: finite estimates and bounds where it never exited."""
    one = occ.sel(at).sel(level=n)
    gamma = one["Gamma"].values
    tau = one["residence_time"].values
    occupied = np.nan_to_num(one["time_in_level"].values) > 0
    seen = occupied & np.isfinite(tau)
    never = occupied & ~np.isfinite(tau)
    return {"Gamma": gamma[seen], "tau": tau[seen], "low": one["residence_time_low"].values[seen],
            "high": one["residence_time_high"].values[seen], "bound_Gamma": gamma[never],
            "bound": one["residence_time_lower_bound"].values[never]}


def plot(occ, continuation_dwell_periods: float | None = None):
    """``occ``: granpipe.analysis.occupation.occupation_dataset over Gamma and N at one (phi, f);
    ``continuation_dwell_periods``: the step drawn dashed (default: the dataset's attribute, else 300)."""
    dwell = continuation_dwell_periods or float(occ.attrs.get("continuation_dwell_periods",
                                                              CONTINUATION_DWELL_PERIODS))
    phi, f = (float(occ[dim].values[0]) for dim in ("phi", "f"))
    sizes = [int(n) for n in occ["N"].values]
    fig, axes = new_figure(max(2.7 * len(sizes), MIN_WIDTH_IN), 3.4, ncols=len(sizes), squeeze=False, sharey=True)
    colours = level_colours(occ.sizes["level"])
    for ax, n_grains in zip(axes[0], sizes):
        at = {"phi": phi, "N": n_grains, "f": f}
        for n in range(n_grains + 1):
            p = level_points(occ, at, n)
            offset = 0.06 * (n - n_grains / 2)          # side by side where levels share a Gamma
            ax.errorbar(p["Gamma"] + offset, p["tau"], yerr=[p["tau"] - p["low"], p["high"] - p["tau"]],
                        fmt="o", ms=3, lw=0.8, color=colours[n], label=f"n = {roman(n)}")
            ax.plot(p["bound_Gamma"] + offset, p["bound"], "^", ms=4, color=colours[n], mec="k", mew=0.4)
        periods = np.nanmax(occ["run_periods"].sel(at).values)
        ax.axhline(periods, color="k", lw=0.8)
        ax.axhline(dwell, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_title(f"N = {n_grains}", fontsize=8)
        ax.set_xlabel(r"$\Gamma = A(2\pi f)^2/g$")
        gamma = occ["Gamma"].values[np.isfinite(occ["runs"].sel(at).values)]
        if gamma.size:
            ax.set_xlim(gamma.min() - 0.5, gamma.max() + 0.5)
    axes[0, 0].set_ylabel("mean residence time (periods)")
    handles = [Line2D([], [], ls="", marker="o", color=colours[n], label=f"n = {roman(n)}")
               for n in range(occ.sizes["level"])]
    handles += [Line2D([], [], ls="", marker="^", color="0.5", mec="k", mew=0.4,
                       label="never left: 95 % lower bound"),
                Line2D([], [], color="k", lw=0.8, label="one run"),
                Line2D([], [], color="k", lw=0.8, ls="--", label=f"continuation step ({dwell:g} periods)")]
    legend_below(fig, handles)
    title_to_width(fig, "Mean residence time in each level (95 % intervals)", f"$\\phi$ = {phi:g}, f = {f:g} Hz")
    return fig
