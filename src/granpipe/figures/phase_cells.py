"""Cells of the phase diagrams (Figs. 6 and 7): one per simulated point, coloured
by its most probable state, faded by that state's probability, with the
boundaries where a probability crosses one half drawn along cell edges.

Cells, not onset curves: at low frequency a mode can give way again as Gamma
grows, and a boundary drawn as "first Gamma of the mode" would hide that.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.colors import to_rgb
from matplotlib.patches import Rectangle

FADE_FLOOR = 0.25
"""Colour weight of a cell whose most probable state holds no replica; a cell
that holds all of them is drawn in full colour, and linearly in between."""


def cell_edges(centres):
    """Edges halfway between centres, the outer ones half a spacing out."""
    centres = np.asarray(centres, dtype=float)
    if len(centres) == 1:
        return centres + np.array([-0.5, 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.r_[2 * centres[0] - mid[0], mid, 2 * centres[-1] - mid[-1]]


def faded(colour, probability: float) -> tuple[float, float, float]:
    """``colour`` mixed with white: full at probability 1, FADE_FLOOR of it at 0."""
    weight = FADE_FLOOR + (1.0 - FADE_FLOOR) * float(np.clip(probability, 0.0, 1.0))
    return tuple(1.0 - weight * (1.0 - c) for c in to_rgb(colour))


def draw_cells(ax, x_centres, y_centres, index, probability, palette, hatched=None):
    """Rectangles for the finite cells of ``index`` (x, y): colour ``palette[index]``
    faded by ``probability``; ``hatched`` (x, y) bool adds a hatch."""
    x_edges, y_edges = cell_edges(x_centres), cell_edges(y_centres)
    patches, colours, hatch = [], [], []
    for i, j in zip(*np.nonzero(np.isfinite(index))):
        patches.append(Rectangle((x_edges[i], y_edges[j]), x_edges[i + 1] - x_edges[i], y_edges[j + 1] - y_edges[j]))
        colours.append(faded(palette[int(index[i, j])], probability[i, j]))
        if hatched is not None and hatched[i, j]:
            hatch.append(patches[-1])
    ax.add_collection(PatchCollection(patches, facecolors=colours, edgecolors="white", linewidths=0.2))
    if hatch:
        ax.add_collection(PatchCollection([Rectangle(p.get_xy(), p.get_width(), p.get_height()) for p in hatch],
                                          facecolors="none", edgecolors="0.35", hatch="////", linewidths=0))
    ax.set_xlim(x_edges[0], x_edges[-1])
    ax.set_ylim(y_edges[0], y_edges[-1])


def boundary_segments(above, x_edges, y_edges):
    """Cell edges between a cell where ``above`` (x, y) is 1 and a neighbour where it is 0;
    NaN cells (not simulated) have no boundary."""
    segments = []
    for i, j in np.ndindex(above.shape):
        if i + 1 < above.shape[0] and abs(above[i, j] - above[i + 1, j]) == 1:
            segments.append([(x_edges[i + 1], y_edges[j]), (x_edges[i + 1], y_edges[j + 1])])
        if j + 1 < above.shape[1] and abs(above[i, j] - above[i, j + 1]) == 1:
            segments.append([(x_edges[i], y_edges[j + 1]), (x_edges[i + 1], y_edges[j + 1])])
    return segments


def draw_boundary(ax, x_centres, y_centres, above, **style):
    """Where the (x, y) indicator ``above`` changes (NaN: not simulated)."""
    segments = boundary_segments(above, cell_edges(x_centres), cell_edges(y_centres))
    ax.add_collection(LineCollection(segments, **style))


def half_crossing(probability):
    """1 where a probability is at least one half, 0 below, NaN where it is not defined."""
    probability = np.asarray(probability, dtype=float)
    return np.where(np.isfinite(probability), (probability >= 0.5).astype(float), np.nan)
