"""Fig. 6: phase diagram in (phi, Gamma) at one N: the most probable n at each point.

Each simulated point is a cell coloured by the n that most replicas end in
(numeral inside: 0, I, ..., N), faded where that n holds fewer of them; a
'+' in the corner marks a point where more than one state was found. Black
lines: solid where P(n > 0) crosses 1/2 (NRM | PRM), dashed where P(n = N)
crosses 1/2 (PRM | CRM). Magenta dotted: the same boundaries for the
paper's protocol (one run from the paper's start). Hatched: most replicas
are still unresolved at the end of the run.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from granpipe.analysis.states import n_probabilities, paper_protocol_n
from granpipe.figures import mode_label, new_figure, roman
from granpipe.figures.fig7_phase_diagram_N import PAPER_STYLE
from granpipe.figures.phase_cells import cell_edges, draw_boundary, draw_cells, half_crossing
from granpipe.wording import plural


def plot(states):
    """``states``: granpipe.analysis.aggregate_states over Gamma and phi at one (N, f)."""
    n_grains, f = int(states["N"].values[0]), float(states["f"].values[0])
    at = {"N": n_grains, "f": f}
    p = n_probabilities(states).sel(at).transpose("phi", "Gamma", "n_resonant").values[..., : n_grains + 1]
    defined = np.isfinite(p[..., 0])
    index = np.where(defined, np.nanargmax(np.nan_to_num(p, nan=-1.0), axis=-1), np.nan)
    probability = np.nanmax(np.nan_to_num(p, nan=-1.0), axis=-1)
    palette = [colormaps["viridis"](k / max(n_grains, 1)) for k in range(n_grains + 1)]
    phi, gamma = states["phi"].values, states["Gamma"].values
    unresolved = states["unresolved_fraction"].sel(at).transpose("phi", "Gamma").values
    fig, ax = new_figure(5.5, 5.2)
    draw_cells(ax, phi, gamma, index, probability, palette, hatched=unresolved >= 0.5)
    resonant = np.where(defined, p[..., 1:].sum(axis=-1), np.nan)
    draw_boundary(ax, phi, gamma, half_crossing(resonant), colors="k", linewidths=1.2)
    draw_boundary(ax, phi, gamma, half_crossing(np.where(defined, p[..., n_grains], np.nan)), colors="k",
                  linewidths=1.2, linestyles="dashed")
    paper = paper_protocol_n(states).sel(at).transpose("phi", "Gamma").values
    for level in (0, n_grains - 1):
        above = np.where(np.isfinite(paper), (paper > level).astype(float), np.nan)
        draw_boundary(ax, phi, gamma, above, **PAPER_STYLE)
    found = states["states_found"].sel(at).transpose("phi", "Gamma").values
    x_edges, y_edges = cell_edges(phi), cell_edges(gamma)
    for i, j in zip(*np.nonzero(defined)):
        dark = index[i, j] < 0.6 * n_grains and probability[i, j] > 0.5
        ax.text(phi[i], gamma[j], roman(int(index[i, j])), ha="center", va="center", fontsize=4.5,
                color="white" if dark else "k")
        if found[i, j] > 1:
            ax.text(x_edges[i + 1], y_edges[j + 1], "+", ha="right", va="top", fontsize=4, color="k")
    ax.set_xlabel(r"filling fraction $\phi = N d / L$")
    ax.set_ylabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    replicas = int(np.nanmax(states["replicas"].values))
    ax.set_title(f"Most probable mode n, N = {n_grains}, f = {f:g} Hz, {plural(replicas, 'replica')} a point")
    handles = [Patch(color=palette[k], label=mode_label(k, n_grains)) for k in range(n_grains + 1)]
    handles += [Line2D([], [], color="k", label="P(n > 0) = 1/2"),
                Line2D([], [], color="k", ls="--", label=f"P(n = {n_grains}) = 1/2"),
                Line2D([], [], color="m", ls=":", label="paper's protocol boundaries"),
                Patch(facecolor="white", edgecolor="0.35", hatch="////", lw=0, label="most replicas unresolved")]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=6.5,
               title="faded: fewer replicas; +: more than one state found", title_fontsize=6.5)
    return fig
