"""Fig. 7: phase diagram in (N, Gamma) at one phi, one panel per frequency.

Each simulated point is a cell coloured by its mode; the black lines are the
mode boundaries (NRM | PRM solid, PRM | CRM dashed). Cells, not onset curves:
at low frequency a mode can give way again as Gamma grows, and a boundary
drawn as "first Gamma of the mode" would hide that. Where the analysis
window spans a state switch the cell has the final state's mode, hatched.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from granpipe.analysis.modes import MODES
from granpipe.analysis.sweep import final_state_shown, final_state_view
from granpipe.figures import SWITCH_LABEL, new_figure

COLOURS = ("0.85", "#9ecae1", "#fc9272")
"""One per mode, in the order of granpipe.analysis.modes.MODES (NRM, PRM, CRM)."""
HATCH = "////"


def cell_edges(centres):
    """Edges halfway between centres, the outer ones half a spacing out."""
    centres = np.asarray(centres, dtype=float)
    if len(centres) == 1:
        return centres + np.array([-0.5, 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.r_[2 * centres[0] - mid[0], mid, 2 * centres[-1] - mid[-1]]


def boundary_segments(index, x_edges, y_edges, level):
    """Cell edges between a cell above ``level`` and a simulated one at or below it."""
    above = np.where(np.isfinite(index), index > level, np.nan)
    segments = []
    for i, j in np.ndindex(above.shape):
        if i + 1 < above.shape[0] and abs(above[i, j] - above[i + 1, j]) == 1:
            segments.append([(x_edges[i + 1], y_edges[j]), (x_edges[i + 1], y_edges[j + 1])])
        if j + 1 < above.shape[1] and abs(above[i, j] - above[i, j + 1]) == 1:
            segments.append([(x_edges[i], y_edges[j + 1]), (x_edges[i + 1], y_edges[j + 1])])
    return segments


def plot(sweep):
    """``sweep``: from granpipe.analysis.aggregate over Gamma, N and f at one phi."""
    phi = float(sweep["phi"].values[0])
    freqs = sweep["f"].values
    fig, axes = new_figure(3.4 * len(freqs), 3.8, ncols=len(freqs), sharey=True, squeeze=False)
    cmap, norm = ListedColormap(COLOURS), BoundaryNorm([-0.5, 0.5, 1.5, 2.5], len(MODES))
    sizes = sweep["N"].values
    for ax, f in zip(axes[0], freqs):
        index = final_state_view(sweep, "mode_index").sel(phi=phi, f=f).transpose("N", "Gamma").values
        final = final_state_shown(sweep).sel(phi=phi, f=f).transpose("N", "Gamma").values
        simulated = np.isfinite(index).any(axis=0)  # each frequency may have its own Gamma grid
        gamma, index, final = sweep["Gamma"].values[simulated], index[:, simulated], final[:, simulated]
        x_edges, y_edges = cell_edges(sizes), cell_edges(gamma)
        ax.pcolormesh(x_edges, y_edges, np.ma.masked_invalid(index).T, cmap=cmap, norm=norm,
                      edgecolors="white", linewidth=0.2)
        for i, j in zip(*np.nonzero(final)):
            ax.add_patch(Rectangle((x_edges[i], y_edges[j]), x_edges[i + 1] - x_edges[i],
                                   y_edges[j + 1] - y_edges[j], fill=False, hatch=HATCH, lw=0, color="0.25"))
        for level, style in ((0.5, "solid"), (1.5, "dashed")):
            ax.add_collection(LineCollection(boundary_segments(index, x_edges, y_edges, level),
                                             colors="k", linestyles=style, linewidths=1.2))
        ax.set_title(f"f = {float(f):g} Hz")
        ax.set_xlabel("number of grains N")
        ax.set_xticks(sizes)
    axes[0, 0].set_ylabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    handles = [Patch(color=c, label=m) for c, m in zip(COLOURS, MODES)]
    handles += [Line2D([], [], color="k", label="boundary NRM | PRM"),
                Line2D([], [], color="k", ls="--", label="boundary PRM | CRM"),
                Patch(facecolor="white", edgecolor="0.25", hatch=HATCH, lw=0, label=SWITCH_LABEL)]
    fig.legend(handles=handles, loc="outside lower center", ncols=3)
    fig.suptitle(f"Resonant modes of chains of N grains, $\\phi$ = {phi:g}: non-resonant (NRM), "
                 "partial (PRM), complete (CRM)")
    return fig
