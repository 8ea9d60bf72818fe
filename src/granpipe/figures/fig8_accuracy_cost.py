"""Fig. 8 (ours): what accuracy costs in time, for each integrator and setting.

(a) single collisions against their closed form: the largest relative error
over the collision cases versus the wall time of all cases, per error kind;
(b) one point's steady state (the ladder's attributes name it) as
statistics over replicas against a fine event reference run from the same
starts: the relative error of a shared state's mean E_t, the error of its
mean impact phase and the total-variation distance of the state fractions,
with 95 % bootstrap intervals, versus the wall time per 1000 periods; the
dashed line is the fraction distance that as many resampled starts of the
reference itself reach, below which a difference in fractions is not
resolved. Each
point is one step (Verlet, dt) or one resolution (event, steps per contact),
labelled with it.
"""

from __future__ import annotations

import numpy as np

from granpipe.figures import new_figure
from granpipe.wording import plural

COLOURS = {"verlet": "tab:blue", "event": "tab:red"}
COLLISION_ERRORS = {"collision_duration_error": ("duration", "o"),
                    "collision_restitution_error": ("velocity restitution", "s"),
                    "collision_overlap_error": ("peak overlap", "^")}
STEADY_ERRORS = {"steady_energy_error": ("E_t of a shared state (relative)", "o"),
                 "steady_phase_error": ("impact phase of a shared state (periods)", "^"),
                 "steady_fraction_distance": ("state fractions (TV distance)", "s")}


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


LABEL_OFFSETS_PT = ((3, 3), (3, -9), (-3, 3), (-3, -9), (3, 9), (3, -15))
"""Where a setting's label may go, relative to its point [pt], in order of preference;
a negative x puts the label to the left of the point."""
LABEL_FONT_PT = 5.5


def label_boxes(ax, items, font_pt: float = LABEL_FONT_PT) -> list[tuple[float, float, float, float, tuple]]:
    """(left, bottom, right, top) in pixels and the chosen offset of each finite item
    (x, y, text, colour): the first offset whose box, estimated from the font size
    (0.6 em a character), overlaps no box placed before, else the first. Neighbouring
    settings (32 and 40 steps a contact) cost about the same and err about the same,
    so their labels would otherwise sit on each other."""
    ax.get_xlim(), ax.get_ylim()               # apply any pending autoscaling
    px_per_pt = ax.figure.dpi / 72.0
    placed = []
    for x, y, text, _ in items:
        if not (np.isfinite(x) and np.isfinite(y)):
            continue
        px, py = ax.transData.transform((x, y))
        width, height = 0.6 * font_pt * len(text) * px_per_pt, font_pt * px_per_pt

        def box(offset):
            dx, dy = offset[0] * px_per_pt, offset[1] * px_per_pt
            left = px + dx if dx >= 0 else px + dx - width
            return (left, py + dy, left + width, py + dy + height, offset)

        free = [b for b in map(box, LABEL_OFFSETS_PT)
                if not any(b[0] < p[2] and p[0] < b[2] and b[1] < p[3] and p[1] < b[3] for p in placed)]
        placed.append(free[0] if free else box(LABEL_OFFSETS_PT[0]))
    return placed


def place_labels(ax, items, font_pt: float = LABEL_FONT_PT) -> None:
    """Annotate each finite item (x, y, text, colour) where :func:`label_boxes` puts it."""
    finite = [item for item in items if np.isfinite(item[0]) and np.isfinite(item[1])]
    for (x, y, text, colour), box in zip(finite, label_boxes(ax, finite, font_pt)):
        offset = box[4]
        ax.annotate(text, (x, y), xytext=offset, textcoords="offset points", fontsize=font_pt, color=colour,
                    ha="left" if offset[0] >= 0 else "right", va="bottom")


def _panel(ax, ladder, prefix, cost, errors):
    integrator = ladder[f"{prefix}_integrator"].values
    labels = _setting_labels(ladder, prefix)
    items = []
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
            if f"{var}_low" in ladder:
                low, high = ladder[f"{var}_low"].values[order], ladder[f"{var}_high"].values[order]
                ax.vlines(cost[order], _positive(low), _positive(high), color=COLOURS[name], lw=0.6)
            if k == 0:
                items += [(cost[i], error[i], labels[i], COLOURS[name]) for i in order]
    ax.set_xscale("log")
    ax.set_yscale("log")
    place_labels(ax, items)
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
    for name, colour in COLOURS.items():
        use = ladder["steady_integrator"].values == name
        if use.any():
            order = np.flatnonzero(use)[np.argsort(steady_cost[use])]
            ax_b.plot(steady_cost[order], ladder["steady_fraction_distance_null"].values[order], ls="--",
                      marker="_", ms=12, color=colour, lw=0.6, alpha=0.6)
    ax_b.plot([], [], ls="--", marker="_", ms=12, color="0.3", lw=0.6,
              label="fraction distance the starts cannot resolve")
    _panel(ax_b, ladder, "steady", steady_cost, STEADY_ERRORS)
    ax_b.set_xlabel("wall time per 1000 periods of one run (s)")
    ax_b.set_ylabel("error against the reference (95 % bootstrap intervals)")
    ax_b.set_title(f"(b) steady state over {plural(ladder.attrs['replicas'], 'start')}, {_point_label(ladder.attrs)}",
                   fontsize=8)
    fig.suptitle("What accuracy costs: Verlet (fixed step dt) and event (steps per contact)")
    return fig
