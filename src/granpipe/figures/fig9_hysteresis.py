"""Fig. 9 (ours): hysteresis. n and E_t / N^2 along continuation sweeps up and
down in Gamma, one column per chain length N.

Each step of a sweep starts from the previous step's final state, so a sweep
follows one state for as long as it exists; the up and down sweeps part where
two states coexist. Shaded: the Gamma values where the two sweeps end in
different states. Dashed: the master equation E_t = n m v_g^2 / 2 for each n,
so that each branch's energy can be read against its own n. A step still
unresolved at its end (no state yet) is left out of the lines.
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from granpipe import physics
from granpipe.figures import new_figure, roman, sweep_scene
from granpipe.workflow.plan import DIRECTIONS

COLOURS = {"up": "tab:red", "down": "tab:blue"}
MARKERS = {"up": "^", "down": "v"}


def disagreement(states, at) -> np.ndarray:
    """(Gamma,) True where both sweeps ended resolved, in different states."""
    up = states["branch_attractor"].sel(direction="up", **at).values
    down = states["branch_attractor"].sel(direction="down", **at).values
    return (up >= 0) & (down >= 0) & (up != down)


def shade_spans(ax, gamma: np.ndarray, mask: np.ndarray, **style) -> None:
    """Shade each run of True in ``mask`` as a band from half a step before to half after."""
    if not mask.any():
        return
    edges = np.r_[gamma[0] - (gamma[1] - gamma[0]) / 2 if len(gamma) > 1 else gamma[0] - 0.5,
                  (gamma[1:] + gamma[:-1]) / 2,
                  gamma[-1] + (gamma[-1] - gamma[-2]) / 2 if len(gamma) > 1 else gamma[-1] + 0.5]
    for i in np.flatnonzero(mask):
        ax.axvspan(edges[i], edges[i + 1], lw=0, **style)


def master_curves(ax, scene, n_grains: int, phi: float, f: float, gamma: np.ndarray) -> None:
    """The master equation E_t / N^2 [mJ] for n = 1..N, each labelled with its numeral."""
    d = scene.grains.diameter_m
    mass = physics.grain_mass_kg(d, scene.grains.density_kg_m3)
    fine = np.linspace(gamma.min(), gamma.max(), 100)
    amplitude = physics.amplitude_from_gamma_m(fine, f)
    for n in range(1, n_grains + 1):
        e = physics.master_equation_energy_J(n, mass, n_grains, d, phi, amplitude, f) / n_grains**2 * 1e3
        ax.plot(fine, e, "--", color="0.6", lw=0.6, zorder=1)
        ax.annotate(roman(n), (fine[-1], e[-1]), xytext=(2, 0), textcoords="offset points",
                    fontsize=6, color="0.4", va="center")


def plot(states):
    """``states``: granpipe.analysis.aggregate_states of continuation sweeps at one (phi, f)."""
    scene = sweep_scene(states)
    phi, f = (float(states[dim].values[0]) for dim in ("phi", "f"))
    sizes = [int(n) for n in states["N"].values]
    fig, axes = new_figure(2.6 * len(sizes), 4.6, nrows=2, ncols=len(sizes), sharex=True, squeeze=False)
    gamma = states["Gamma"].values
    for col, n_grains in enumerate(sizes):
        at = {"phi": phi, "N": n_grains, "f": f}
        ax_n, ax_e = axes[0, col], axes[1, col]
        apart = disagreement(states, at)
        for ax in (ax_n, ax_e):
            shade_spans(ax, gamma, apart, color="0.88", zorder=0)
        master_curves(ax_e, scene, n_grains, phi, f, gamma)
        for direction in DIRECTIONS:
            sel = dict(direction=direction, **at)
            n = states["branch_n_resonant"].sel(sel).values
            e = states["branch_E_t"].sel(sel).values / n_grains**2 * 1e3
            ok = np.isfinite(n)
            style = dict(color=COLOURS[direction], marker=MARKERS[direction], ms=3, lw=0.8)
            ax_n.plot(gamma[ok], n[ok], drawstyle="steps-mid", label=f"sweep {direction}", **style)
            ax_e.plot(gamma[ok], e[ok], label=f"sweep {direction}", **style)
        ax_n.set_title(f"N = {n_grains}")
        ax_n.set_yticks(range(n_grains + 1), [roman(k) for k in range(n_grains + 1)])
        ax_n.set_ylim(-0.4, n_grains + 0.4)
        ax_e.set_xlabel(r"$\Gamma = A(2\pi f)^2/g$")
    axes[0, 0].set_ylabel("mode (n resonant grains)")
    axes[1, 0].set_ylabel(r"$E_t / N^2$ (mJ)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [Line2D([], [], ls="--", color="0.6", lw=0.6), Patch(color="0.88")]
    labels += ["master equation, n = I, II, ...", "sweeps end in different states"]
    fig.legend(handles, labels, loc="outside lower center", ncols=4)
    fig.suptitle(f"Hysteresis: continuation up and down in $\\Gamma$, $\\phi$ = {phi:g}, f = {f:g} Hz "
                 "(each step starts from the previous one's final state)")
    return fig
