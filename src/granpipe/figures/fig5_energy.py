"""Fig. 5: time-averaged chain energy E_t / N^2 versus Gamma, N = 2..5, every
state found at each point; and E_t / (n N^2) versus A / (N d) for all states.

(a) One panel per chain length N. Each disc is a state found at a point (granpipe.analysis.states): its
area is proportional to the fraction of the replicas that end in it; a state
found only by a seed or a continuation step (fraction 0) is a small ring.
The thin lines are the continuation sweeps (solid: up in Gamma, dotted:
down), the crosses the paper's protocol (one run from the paper's start: the
state it ends in, on the paper sweep's own Gamma grid). Dashed: the master equation E_t / N^2 = n E_1 / N^2 for each
n = 1..N, labelled I, II, ... at its right end.

(b) E_t / (n N^2) of every resonant state against the relative amplitude
A / (N d): the master equation predicts one curve per chain for all n, the
per-grain energy 2 m d^2 f^2 [(1/phi - 1) + 2A/(N d)]^2 (dashed for each N).
The paper draws (b) as an inset; here it is a panel, so that neither hides
the other.
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D

from granpipe import physics
from granpipe.figures import new_figure, roman, sweep_scene
from granpipe.wording import plural

AREA_FULL = 60.0
"""Marker area [pt^2] of a state that holds every replica."""
AREA_SEEN = 6.0
"""Marker area of a state found at a point by a seed or a sweep only."""


def state_points(states, at) -> dict[str, np.ndarray]:
    """Every found state at every Gamma of one (phi, N, f): Gamma, E_t [J], n, fraction."""
    found = states["attractor_found"].sel(at).values > 0              # (Gamma, attractor)
    gamma = np.broadcast_to(states["Gamma"].values[:, None], found.shape)
    n = np.broadcast_to(states["attractor_n_resonant"].values[None, :], found.shape)
    return {"Gamma": gamma[found], "E_t": states["attractor_E_t"].sel(at).values[found],
            "n": n[found], "fraction": np.nan_to_num(states["attractor_fraction"].sel(at).values[found])}


def marker_areas(fraction: np.ndarray) -> np.ndarray:
    return np.where(fraction > 0, AREA_FULL * fraction, AREA_SEEN)


def _master(scene, n_grains, phi, f, amplitude_m, n):
    d = scene.grains.diameter_m
    mass = physics.grain_mass_kg(d, scene.grains.density_kg_m3)
    return physics.master_equation_energy_J(n, mass, n_grains, d, phi, amplitude_m, f)


def _panel_a(ax, states, paper, scene, at, colour):
    n_grains, phi, f = at["N"], at["phi"], at["f"]
    pts = state_points(states, at)
    seen = pts["fraction"] > 0
    ax.scatter(pts["Gamma"][seen], pts["E_t"][seen] / n_grains**2 * 1e3, s=marker_areas(pts["fraction"][seen]),
               color=colour, alpha=0.55, lw=0, zorder=3)
    ax.scatter(pts["Gamma"][~seen], pts["E_t"][~seen] / n_grains**2 * 1e3, s=AREA_SEEN, facecolor="none",
               edgecolor=colour, lw=0.6, zorder=3)
    gamma = states["Gamma"].values
    for direction, style in (("up", "-"), ("down", ":")):
        e = states["branch_E_t"].sel(direction=direction, **at).values / n_grains**2 * 1e3
        ok = np.isfinite(e)
        ax.plot(gamma[ok], e[ok], style, color=colour, lw=0.7, zorder=2)
    if paper is None:
        paper_gamma, paper_e = gamma, states["replica_E_t"].sel(replica=0, **at).values
    else:
        paper_gamma, paper_e = paper["Gamma"].values, paper["final_state_E_t"].sel(at).values
    ax.plot(paper_gamma, paper_e / n_grains**2 * 1e3, "x", ms=3, mew=0.7, color="k", zorder=4)
    fine = np.linspace(gamma.min(), gamma.max(), 100)
    amplitude = physics.amplitude_from_gamma_m(fine, f)
    for n in range(1, n_grains + 1):
        e = _master(scene, n_grains, phi, f, amplitude, n) / n_grains**2 * 1e3
        ax.plot(fine, e, "--", color=colour, lw=0.5, alpha=0.7, zorder=1)
        ax.annotate(roman(n), (fine[-1], e[-1]), xytext=(2, 0), textcoords="offset points", fontsize=5.5,
                    color=colour, va="center")
    ax.margins(x=0.1)     # room for the numerals at the right end


def _panel_b(ax, states, scene, at, colour):
    n_grains, phi, f = at["N"], at["phi"], at["f"]
    pts = state_points(states, at)
    resonant = pts["n"] > 0
    amplitude = physics.amplitude_from_gamma_m(pts["Gamma"][resonant], f)
    x = amplitude / (n_grains * scene.grains.diameter_m)
    y = pts["E_t"][resonant] / (pts["n"][resonant] * n_grains**2) * 1e3
    ax.scatter(x, y, s=marker_areas(pts["fraction"][resonant]), color=colour, alpha=0.55, lw=0,
               label=f"N = {n_grains}")


def _collapse_curve(ax, scene, phi, f):
    """E_1 / N^2 = 2 m d^2 f^2 [(1/phi - 1) + 2A/(N d)]^2, the same for every N (a chain of one grain)."""
    a_nd = np.linspace(0.0, ax.get_xlim()[1], 50)
    d = scene.grains.diameter_m
    ax.plot(a_nd, _master(scene, 1, phi, f, a_nd * d, 1) * 1e3, "k--", lw=0.8,
            label=r"$2 m d^2 f^2 [(1/\phi - 1) + 2A/(Nd)]^2$")


def plot(states, paper=None):
    """``states``: granpipe.analysis.aggregate_states over Gamma and N at one (phi, f);
    ``paper``: the sweep of the paper's protocol (granpipe.analysis.aggregate, its own
    Gamma grid), whose final states are the crosses; without it, replica 0 of ``states``.
    Panels (a) one per N, left to right, then (b) for all chains."""
    scene = sweep_scene(states)
    phi, f = (float(states[dim].values[0]) for dim in ("phi", "f"))
    sizes = [int(n) for n in states["N"].values]
    fig, axes = new_figure(2.4 * len(sizes) + 3.2, 4.0, ncols=len(sizes) + 1,
                           width_ratios=[1.0] * len(sizes) + [1.3])
    axes = np.atleast_1d(axes)
    panels_a, ax_b = axes[:-1], axes[-1]
    for k, (ax, n_grains) in enumerate(zip(panels_a, sizes)):
        at = {"phi": phi, "N": n_grains, "f": f}
        _panel_a(ax, states, paper, scene, at, f"C{k}")
        _panel_b(ax_b, states, scene, at, f"C{k}")
        ax.set_title(f"(a) N = {n_grains}")
        ax.set_xlabel(r"$\Gamma = A(2\pi f)^2/g$")
    _collapse_curve(ax_b, scene, phi, f)
    legend = [Line2D([], [], ls="", marker="o", ms=np.sqrt(AREA_FULL), color="0.5", alpha=0.55,
                     label="a state; area: fraction of replicas"),
              Line2D([], [], ls="", marker="o", mfc="none", color="0.5", label="found by seed or sweep only"),
              Line2D([], [], color="0.3", lw=0.7, label="continuation up"),
              Line2D([], [], color="0.3", lw=0.7, ls=":", label="continuation down"),
              Line2D([], [], ls="", marker="x", color="k", label="paper's protocol (one start)"),
              Line2D([], [], ls="--", color="0.3", lw=0.5, label="master equation, n = I, II, ...")]
    fig.legend(handles=legend, loc="outside lower center", ncols=6, fontsize=6.5)
    panels_a[0].set_ylabel(r"$E_t / N^2$ (mJ)")
    ax_b.set_xlabel("relative amplitude A / (N d)")
    ax_b.set_ylabel(r"$E_t / (n N^2)$ (mJ)")
    ax_b.set_title("(b) energy per resonant grain, n > 0")
    ax_b.legend(loc="upper left", fontsize=6.5)
    replicas = int(np.nanmax(states["replicas"].values))
    fig.suptitle(f"Time-averaged chain energy of each state, $\\phi$ = {phi:g}, f = {f:g} Hz, "
                 f"{plural(replicas, 'replica')} a point")
    return fig
