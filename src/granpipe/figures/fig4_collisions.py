"""Fig. 4: one chain-wall and one chain-chain collision in close-up.

Rows: (a, d) positions, shifted so that the grains do not overlap on the
plot; (b, e) velocities over v_0 = 2 pi A f, with the wall velocity; (c, f)
the forces on the left and right walls. Every contact episode in a close-up
is marked by a bar over its duration, labelled with that duration in units
of T.
"""

from __future__ import annotations

import numpy as np

from granpipe.figures import new_figure


def _chain_chain_time(run, halfwidth_s):
    """Peak time of the strongest grain-grain contact that no wall contact
    comes within a close-up's half-width of; the strongest one if none is clear."""
    n = int(run.attrs["N"])
    t0, t1 = run["time"].values[[0, -1]]
    contact = run["episode_contact"].values
    peak_t = run["episode_peak_time"].values
    inside = (peak_t > t0 + halfwidth_s) & (peak_t < t1 - halfwidth_s)
    wall = inside & ((contact == 0) | (contact == n))
    grain = np.flatnonzero(inside & (contact > 0) & (contact < n))
    if not len(grain):
        raise ValueError("no grain-grain contact inside the trajectory window; widen it")
    clear = [i for i in grain if not np.any(np.abs(peak_t[wall] - peak_t[i]) < halfwidth_s)]
    pool = clear or list(grain)
    return peak_t[max(pool, key=lambda i: run["episode_peak_force"].values[i])]


def _chain_wall_time(run, halfwidth_s):
    t = run["time"].values
    usable = (t > t[0] + halfwidth_s) & (t < t[-1] - halfwidth_s)
    force = np.where(usable[:, None], run["wall_force"].values, -np.inf)
    return t[np.unravel_index(np.argmax(force), force.shape)[0]]


def _closeup(axes, run, centre_s, halfwidth_s, letters):
    n = int(run.attrs["N"])
    period_s = 1.0 / float(run.attrs["f"])
    amplitude = float(run.attrs["derived_amplitude_m"])
    omega = float(run.attrs["derived_omega_rad_s"])
    v0 = float(run.attrs["derived_wall_speed_amplitude_m_s"])
    t = run["time"].values
    sel = np.abs(t - centre_s) <= halfwidth_s
    tau = (t[sel] - centre_s) / period_s * 1e3  # in 10^-3 T: contacts last ~1e-3 T
    x = run["x"].values[sel] * 1e3
    v = run["v"].values[sel]
    ax_x, ax_v, ax_f = axes

    excursion = np.ptp(x - x[0], axis=0).max()
    spacing = max(1.5 * excursion, 1e-3)
    y = x - x[len(x) // 2] + spacing * np.arange(n)
    for i in range(n):
        ax_x.plot(tau, y[:, i], lw=1, label=f"grain {i + 1}")
    ax_x.set_ylabel(f"$x_i - x_i(t_c) + i \\times {spacing:.2g}$ (mm)")
    ax_x.margins(y=0.12)  # room for the duration labels

    start, end = run["episode_start"].values, run["episode_end"].values
    contact = run["episode_contact"].values
    shown = (end > centre_s - halfwidth_s) & (start < centre_s + halfwidth_s)
    for k in np.flatnonzero(shown):
        c = int(contact[k])
        # bar level: between the two grains of the contact, or outside the chain at a wall
        level = (-0.5 if c == 0 else n - 0.5 if c == n else c - 0.5) * spacing
        a, b = (np.clip([start[k], end[k]], centre_s - halfwidth_s, centre_s + halfwidth_s)
                - centre_s) / period_s * 1e3
        ax_x.plot([a, b], [level, level], "k-", lw=2.5, solid_capstyle="butt")
        ax_x.annotate(f"{(end[k] - start[k]) / period_s * 1e3:.2g}$\\times 10^{{-3}}$ T", ((a + b) / 2, level),
                      xytext=(0, 3), textcoords="offset points", ha="center", fontsize=6)

    for i in range(n):
        ax_v.plot(tau, v[:, i] / v0, lw=1)
    ax_v.plot(tau, amplitude * omega * np.cos(omega * t[sel]) / v0, "k--", lw=1, label="walls")
    ax_v.set_ylabel(r"velocity $v_i / v_0$, $v_0 = 2\pi A f$")
    ax_v.legend(loc="best")

    for w, (name, style) in enumerate((("left wall", "-"), ("right wall", "--"))):
        ax_f.plot(tau, run["wall_force"].values[sel, w], style, color="k" if w == 0 else "tab:red", lw=1,
                  label=name)
    ax_f.set_ylabel("wall force (N)")
    ax_f.set_xlabel(f"$(t - t_c)$ ($10^{{-3}}$ T), $t_c$ = {centre_s / period_s:.4f} T")
    ax_f.legend(loc="best")
    for ax, letter in zip(axes, letters):
        ax.text(0.01, 0.97, f"({letter})", transform=ax.transAxes, va="top", fontweight="bold")


def plot(run, closeup_periods=0.01):
    """``run``: a run Dataset with trajectory samples and contact episodes;
    ``closeup_periods``: half-width of each close-up [T]."""
    period_s = 1.0 / float(run.attrs["f"])
    halfwidth_s = closeup_periods * period_s
    fig, axes = new_figure(7.5, 7.0, nrows=3, ncols=2, sharex="col")
    _closeup(axes[:, 0], run, _chain_wall_time(run, halfwidth_s), halfwidth_s, "abc")
    _closeup(axes[:, 1], run, _chain_chain_time(run, halfwidth_s), halfwidth_s, "def")
    axes[0, 0].set_title("chain-wall collision")
    axes[0, 1].set_title("chain-chain collision")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    fig.suptitle(f"Collisions in close-up, $\\Gamma$ = {float(run.attrs['Gamma']):g}, "
                 f"N = {int(run.attrs['N'])}, $\\phi$ = {float(run.attrs['phi']):g}, "
                 f"f = {float(run.attrs['f']):g} Hz; bars: contact durations in T")
    return fig
