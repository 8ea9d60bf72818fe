"""Fig. 6: phase diagram in (phi, Gamma) at one N: a symbol for each n = 0..N."""

from __future__ import annotations

import numpy as np

from granpipe.figures import mode_label, new_figure

MARKERS = "osD^v<>ph*"


def plot(sweep):
    """``sweep``: from granpipe.analysis.aggregate over Gamma and phi at one (N, f)."""
    n_grains, f = int(sweep["N"].values[0]), float(sweep["f"].values[0])
    n = sweep["n_resonant"].sel(N=n_grains, f=f).transpose("phi", "Gamma").values
    switched = sweep["window_spans_switch"].sel(N=n_grains, f=f).transpose("phi", "Gamma").values
    phi, gamma = np.meshgrid(sweep["phi"].values, sweep["Gamma"].values, indexing="ij")
    fig, ax = new_figure(5.0, 4.0)
    for k in range(n_grains + 1):
        at = n == k
        ax.scatter(phi[at], gamma[at], marker=MARKERS[k % len(MARKERS)], s=18, color=f"C{k}",
                   label=mode_label(k, n_grains))
    flagged = switched == 1
    ax.scatter(phi[flagged], gamma[flagged], marker="x", s=10, color="k", lw=0.6,
               label="state switched within the window")
    ax.set_xlabel(r"filling fraction $\phi = N d / L$")
    ax.set_ylabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    ax.set_title(f"Resonant modes, N = {n_grains}, f = {f:g} Hz: n grains in resonance")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), title="mode n")
    return fig
