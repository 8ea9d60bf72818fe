"""Fig. 5: time-averaged chain energy E_t / N^2 versus Gamma, N = 2..5, with
the master equation; and E_t / (n N^2) versus A / (N d) for all chains.

The paper draws the second as an inset; here it is panel (b), so that
neither hides the other. Where the analysis window spans a state switch, the
point shows the final state's energy and n (hollow marker).
"""

from __future__ import annotations

import numpy as np

from granpipe import physics
from granpipe.analysis.sweep import final_state_shown, final_state_view
from granpipe.figures import SWITCH_LABEL, new_figure, roman, sweep_scene


def runs_of_equal(values):
    """(start, end) index ranges of consecutive equal values."""
    edges = np.flatnonzero(np.diff(values) != 0) + 1
    return zip(np.r_[0, edges], np.r_[edges, len(values)])


def plot(sweep):
    """``sweep``: from granpipe.analysis.aggregate over Gamma and N at one (phi, f)."""
    scene = sweep_scene(sweep)
    d = scene.grains.diameter_m
    phi, f = (float(sweep[dim].values[0]) for dim in ("phi", "f"))
    fig, (ax, ax_b) = new_figure(9.0, 4.0, ncols=2, width_ratios=[1.6, 1])
    gamma = sweep["Gamma"].values
    for k, n_grains in enumerate(sweep["N"].values):
        at = {"phi": phi, "f": f, "N": n_grains}
        c = f"C{k}"
        e = final_state_view(sweep, "E_t_over_N2").sel(at).values * 1e3
        n = final_state_view(sweep, "n_resonant").sel(at).values
        final = final_state_shown(sweep).sel(at).values
        # the master equation says nothing about a chain with no resonant grain
        master = np.where(n > 0, final_state_view(sweep, "master_energy").sel(at).values / n_grains**2 * 1e3,
                          np.nan)
        ax.plot(gamma, e, "-", lw=0.8, color=c)
        ax.plot(gamma[~final], e[~final], "o", ms=2.5, color=c, label=f"N = {int(n_grains)}")
        ax.plot(gamma[final], e[final], "o", ms=3, mfc="none", color=c)
        ax.plot(gamma, master, "--", color=c, lw=0.8)
        ok = np.isfinite(n)
        for a, b in runs_of_equal(n[ok]):
            if b - a >= 2:  # a plateau, not a single point between two switches
                ax.annotate(roman(int(n[ok][a])), (gamma[ok][a:b].mean(), np.nanmax(e[ok][a:b])),
                            xytext=(0, 4), textcoords="offset points", ha="center", fontsize=6.5, color=c)
        locked = ok & (n > 0)
        amplitude = physics.amplitude_from_gamma_m(gamma[locked], f)
        x_b, y_b, hollow = amplitude / (n_grains * d), e[locked] / n[locked], final[locked]
        ax_b.plot(x_b[~hollow], y_b[~hollow], "o", ms=2.5, color=c, label=f"N = {int(n_grains)}")
        ax_b.plot(x_b[hollow], y_b[hollow], "o", ms=3, mfc="none", color=c)
    a_nd = np.linspace(0.0, ax_b.get_xlim()[1], 50)
    mass = physics.grain_mass_kg(d, scene.grains.density_kg_m3)
    ax_b.plot(a_nd, physics.master_equation_energy_J(1, mass, 1, d, phi, a_nd * d, f) * 1e3, "k--", lw=0.8,
              label=r"$2 m d^2 f^2 [(1/\phi - 1) + 2A/(Nd)]^2$")
    ax.plot([], [], "k--", lw=0.8, label=r"master equation, $E_t / N^2 = 2 n m d^2 f^2 [(1/\phi - 1) + 2A/(Nd)]^2$")
    for axis in (ax, ax_b):
        axis.plot([], [], "o", ms=3, mfc="none", color="0.3", label=SWITCH_LABEL)
    ax.set_xlabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    ax.set_ylabel(r"$E_t / N^2$ (mJ)")
    ax.set_title("(a) labels: mode 0, I, II, ... = number n of grains in resonance")
    ax.legend(loc="upper left", fontsize=6.5)
    ax_b.set_xlabel("relative amplitude A / (N d)")
    ax_b.set_ylabel(r"$E_t / (n N^2)$ (mJ)")
    ax_b.set_title("(b) energy per resonant grain, n > 0")
    ax_b.legend(loc="upper left", fontsize=6.5)
    fig.suptitle(f"Time-averaged chain energy (energy window), $\\phi$ = {phi:g}, f = {f:g} Hz")
    return fig
