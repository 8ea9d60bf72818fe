"""Fig. 8 (ours): what accuracy costs in time, for each integrator and setting.

(a) single collisions against their closed form: the largest relative error
over the collision cases versus the wall time of all cases, per error kind;
(b) one point's steady state (the ladder's attributes name it) against a
tight-tolerance run: error of the mean energy, of the impact-count histogram
and of the mean impact phase versus the wall time per 1000 periods. Each point is one step (Verlet, dt) or
one resolution (event, steps per contact), labelled with it.
"""

from __future__ import annotations

import numpy as np

from granpipe.figures import new_figure

COLOURS = {"verlet": "tab:blue", "event": "tab:red"}
COLLISION_ERRORS = {"collision_duration_error": ("duration", "o"),
                    "collision_restitution_error": ("velocity restitution", "s"),
                    "collision_overlap_error": ("peak overlap", "^")}
STEADY_ERRORS = {"steady_energy_error": ("mean energy (relative)", "o"),
                 "steady_impact_histogram_error": ("impact-count histogram (TV distance)", "s"),
                 "steady_impact_phase_error": ("mean impact phase (periods)", "^")}


def _setting_labels(ladder, prefix):
    dt = ladder[f"{prefix}_dt"].values
    steps = ladder[f"{prefix}_contact_steps"].values
    return [f"{d:.0e} s" if np.isfinite(d) else f"{int(k)}/contact" for d, k in zip(dt, steps)]


def _point_label(attrs):
    """The steady-state ladder's point, from its attributes (granpipe.accuracy)."""
    return (f"$\\Gamma$ = {float(attrs['Gamma']):g}, N = {int(attrs['N'])}, "
            f"$\\phi$ = {float(attrs['phi']):g}, f = {float(attrs['f']):g} Hz")


def _positive(values):
    """Errors of exactly zero (exact to rounding) cannot sit on a log axis."""
    return np.where(values > 0, values, np.nan)


def _panel(ax, ladder, prefix, cost, errors):
    integrator = ladder[f"{prefix}_integrator"].values
    labels = _setting_labels(ladder, prefix)
    for name in ("verlet", "event"):
        use = integrator == name
        if not use.any():
            continue
        order = np.flatnonzero(use)[np.argsort(cost[use])]
        for k, (var, (kind, marker)) in enumerate(errors.items()):
            error = _positive(ladder[var].values)
            if error.ndim > 1:
                error = np.nanmax(error, axis=1)  # the worst collision case
            ax.plot(cost[order], error[order], marker=marker, ms=4, color=COLOURS[name],
                    ls="-" if k == 0 else ":", lw=0.8)
            if k == 0:
                for i in order:
                    ax.annotate(labels[i], (cost[i], error[i]), xytext=(3, 3), textcoords="offset points",
                                fontsize=5.5, color=COLOURS[name])
    ax.set_xscale("log")
    ax.set_yscale("log")
    for name, colour in COLOURS.items():
        ax.plot([], [], color=colour, lw=1.5, label=name)
    for kind, marker in errors.values():
        ax.plot([], [], marker=marker, color="0.3", ls="none", label=kind)
    ax.legend(loc="best", fontsize=6.5)


def plot(ladder):
    """``ladder``: from granpipe.accuracy.accuracy_cost."""
    fig, (ax_a, ax_b) = new_figure(9.0, 3.8, ncols=2)
    collision_cost = ladder["collision_wall_clock"].values.sum(axis=1)
    _panel(ax_a, ladder, "collision", collision_cost, COLLISION_ERRORS)
    ax_a.set_xlabel("wall time of the collision cases (s)")
    ax_a.set_ylabel("largest relative error over the cases")
    ax_a.set_title("(a) single collisions vs closed form")
    steady_cost = ladder["steady_wall_clock"].values * 1000.0 / ladder["steady_periods"].values
    _panel(ax_b, ladder, "steady", steady_cost, STEADY_ERRORS)
    ax_b.set_xlabel("wall time per 1000 periods (s)")
    ax_b.set_ylabel("error against the reference run")
    ax_b.set_title(f"(b) steady state, {_point_label(ladder.attrs)}")
    fig.suptitle("What accuracy costs: Verlet (fixed step dt) and event (steps per contact)")
    return fig
