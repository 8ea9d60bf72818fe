"""Fig. 6: phase diagram in (phi, Gamma) at one N: a symbol for each n = 0..N.

Where the analysis window spans a state switch the symbol is the final
state's n, drawn hollow.
"""

from __future__ import annotations

import numpy as np

from granpipe.analysis.sweep import final_state_shown, final_state_view
from granpipe.figures import SWITCH_LABEL, mode_label, new_figure

MARKERS = "osD^v<>ph*"


def plot(sweep):
    """``sweep``: from granpipe.analysis.aggregate over Gamma and phi at one (N, f)."""
    n_grains, f = int(sweep["N"].values[0]), float(sweep["f"].values[0])
    n = final_state_view(sweep, "n_resonant").sel(N=n_grains, f=f).transpose("phi", "Gamma").values
    final = final_state_shown(sweep).sel(N=n_grains, f=f).transpose("phi", "Gamma").values
    phi, gamma = np.meshgrid(sweep["phi"].values, sweep["Gamma"].values, indexing="ij")
    fig, ax = new_figure(5.5, 5.0)
    for k in range(n_grains + 1):
        marker, colour = MARKERS[k % len(MARKERS)], f"C{k}"
        at = (n == k) & ~final
        ax.scatter(phi[at], gamma[at], marker=marker, s=18, color=colour, label=mode_label(k, n_grains))
        at = (n == k) & final
        ax.scatter(phi[at], gamma[at], marker=marker, s=18, facecolors="none", edgecolors=colour, lw=0.8)
    ax.scatter([], [], marker="o", s=18, facecolors="none", edgecolors="0.3", label=SWITCH_LABEL)
    ax.set_xlabel(r"filling fraction $\phi = N d / L$")
    ax.set_ylabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    ax.set_title(f"Resonant modes, N = {n_grains}, f = {f:g} Hz: n grains in resonance")
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=3, title="mode n",
               fontsize="small")
    return fig
