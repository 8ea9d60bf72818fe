"""Fig. 7: phase diagram in (N, Gamma) at one phi, one panel per frequency.

Each simulated point is a cell coloured by its most probable mode over the
replicas (NRM grey, PRM blue, CRM red), faded where that mode holds fewer of
them; a numeral counts the distinct states found where there is more than
one. Black lines are the mode boundaries drawn from probabilities: solid
where P(PRM) + P(CRM), the probability of any resonance, crosses 1/2; dashed
where P(CRM) crosses 1/2. Magenta dotted: the same boundaries for the paper's
protocol (one run from the paper's start). Hatched: most replicas are still
unresolved at the end of the run. Each panel spans the Gamma range simulated
at its frequency. Given an occupation Dataset of long runs (the config's
``fig7_occupation`` study, config/fig7_long.yaml), each frequency's panel
gets a neighbour: the level n that holds most of the time, as a numeral, in
the colour of its mode and faded by its share of the resolved time, with the
boundaries where the time shares of any resonance and of complete resonance
cross one half; where the states hop, this is what a chain does, and the
replicas' panel a snapshot of it.
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from granpipe.analysis.modes import MODES
from granpipe.analysis.states import mode_probabilities, paper_protocol_n
from granpipe.figures import new_figure
from granpipe.figures.phase_cells import draw_boundary, draw_cells, half_crossing
from granpipe.wording import plural

COLOURS = ("0.7", "#4292c6", "#ef3b2c")
"""One per mode, in the order of granpipe.analysis.modes.MODES (NRM, PRM, CRM)."""
PAPER_STYLE = {"colors": "m", "linestyles": "dotted", "linewidths": 1.0}


def panel_arrays(states, phi, f) -> dict[str, np.ndarray]:
    """(N, Gamma) arrays of one panel, on the Gamma values simulated at f."""
    p = mode_probabilities(states).sel(phi=phi, f=f).transpose("N", "Gamma", "mode").values
    simulated = np.isfinite(p[..., 0]).any(axis=0)    # each frequency may have its own Gamma grid
    p = p[:, simulated]
    at = dict(phi=phi, f=f)
    sizes = states["N"].values[:, None]
    paper_n = paper_protocol_n(states).sel(at).transpose("N", "Gamma").values[:, simulated]
    paper_mode = np.where(np.isfinite(paper_n), np.where(paper_n <= 0, 0, np.where(paper_n >= sizes, 2, 1)),
                          np.nan)
    return {
        "Gamma": states["Gamma"].values[simulated],
        "index": np.where(np.isfinite(p[..., 0]), np.nanargmax(np.nan_to_num(p, nan=-1.0), axis=-1), np.nan),
        "probability": np.nanmax(np.nan_to_num(p, nan=-1.0), axis=-1),
        "resonant": p[..., 1] + p[..., 2], "complete": p[..., 2],
        "states_found": states["states_found"].sel(at).transpose("N", "Gamma").values[:, simulated],
        "unresolved": states["unresolved_fraction"].sel(at).transpose("N", "Gamma").values[:, simulated],
        "paper_mode": paper_mode,
    }


def draw_panel(ax, sizes, a) -> None:
    draw_cells(ax, sizes, a["Gamma"], a["index"], a["probability"], COLOURS, hatched=a["unresolved"] >= 0.5)
    draw_boundary(ax, sizes, a["Gamma"], half_crossing(a["resonant"]), colors="k", linewidths=1.2)
    draw_boundary(ax, sizes, a["Gamma"], half_crossing(a["complete"]), colors="k", linewidths=1.2,
                  linestyles="dashed")
    for level in (0.5, 1.5):
        above = np.where(np.isfinite(a["paper_mode"]), (a["paper_mode"] > level).astype(float), np.nan)
        draw_boundary(ax, sizes, a["Gamma"], above, **PAPER_STYLE)
    for i, j in zip(*np.nonzero(a["states_found"] > 1)):
        ax.text(sizes[i], a["Gamma"][j], str(int(a["states_found"][i, j])), ha="center", va="center",
                fontsize=4.5, color="k")


def occupation_arrays(occ, phi, f) -> dict[str, np.ndarray]:
    """(N, Gamma) arrays of the long-run view from an occupation Dataset
    (granpipe.analysis.occupation), on the Gammas simulated at f: the most occupied
    level n (``level``), its share of the resolved time (``share``; time in no level,
    blocks across a jump, left out), the mode of that level (``index``: NRM for n = 0,
    CRM for n = N, PRM between), and the time shares of any resonance and of
    complete resonance, whose half-crossings are the panel's boundaries."""
    one = occ.sel(phi=phi, f=f)
    share = one["occupation"].transpose("N", "Gamma", "level").values
    resolved = np.nansum(share, axis=-1, keepdims=True)
    share = np.where(resolved > 0, share / np.where(resolved > 0, resolved, 1.0), np.nan)
    sizes = one["N"].values.astype(int)
    levels = one["level"].values
    known = np.isfinite(share[..., 0])
    simulated = known.any(axis=0)
    share, known = share[:, simulated], known[:, simulated]
    top = np.nanargmax(np.where(known[..., None], np.nan_to_num(share, nan=-1.0), 0.0), axis=-1)
    n = np.where(known, levels[top], np.nan)
    complete = np.nansum(np.where(levels[None, None, :] == sizes[:, None, None], share, 0.0), axis=-1)
    return {"Gamma": one["Gamma"].values[simulated], "N": sizes, "level": n,
            "share": np.where(known, np.take_along_axis(share, top[..., None], axis=-1)[..., 0], np.nan),
            "index": np.where(known, np.where(n == 0, 0, np.where(n == sizes[:, None], 2, 1)), np.nan),
            "resonant": np.where(known, 1.0 - share[..., 0], np.nan),
            "complete": np.where(known, complete, np.nan)}


def draw_occupation_panel(ax, a) -> None:
    """Cells coloured by the mode of the most occupied level, faded by its share of the
    time, the level as a numeral; boundaries where the time shares cross one half."""
    draw_cells(ax, a["N"], a["Gamma"], a["index"], a["share"], COLOURS)
    draw_boundary(ax, a["N"], a["Gamma"], half_crossing(a["resonant"]), colors="k", linewidths=1.2)
    draw_boundary(ax, a["N"], a["Gamma"], half_crossing(a["complete"]), colors="k", linewidths=1.2,
                  linestyles="dashed")
    for i, j in zip(*np.nonzero(np.isfinite(a["level"]))):
        ax.text(a["N"][i], a["Gamma"][j], str(int(a["level"][i, j])), ha="center", va="center",
                fontsize=4.5, color="k")


def plot(states, occupation=None):
    """``states``: granpipe.analysis.aggregate_states over Gamma, N and f at one phi;
    ``occupation`` (optional): granpipe.analysis.occupation.occupation_dataset of long runs
    over the same axes, drawn beside each frequency's panel as the most occupied level,
    faded by its share of the time, with the same boundaries drawn from time shares."""
    phi = float(states["phi"].values[0])
    freqs = states["f"].values
    views = 1 if occupation is None else 2
    # each panel its own Gamma range: the frequencies are simulated on different grids
    fig, axes = new_figure(3.4 * len(freqs) * views, 4.0, ncols=len(freqs) * views, squeeze=False)
    sizes = states["N"].values
    for k, f in enumerate(freqs):
        ax = axes[0, views * k]
        draw_panel(ax, sizes, panel_arrays(states, phi, f))
        ax.set_title(f"f = {float(f):g} Hz" + (": replicas at the run's end" if views == 2 else ""))
        if views == 2:
            beside = axes[0, views * k + 1]
            if phi in occupation["phi"].values and f in occupation["f"].values:
                long_run = occupation_arrays(occupation, phi, f)
                draw_occupation_panel(beside, long_run)
                beside.set_xticks(long_run["N"])
                beside.set_title(f"f = {float(f):g} Hz: most occupied level, {long_runs(occupation, phi, f)}")
            else:
                beside.set_title(f"f = {float(f):g} Hz: long-run occupation")
                beside.text(0.5, 0.5, "no long runs at this frequency", ha="center", va="center",
                            transform=beside.transAxes, fontsize=7)
                beside.set_xticks([])
                beside.set_yticks([])
    for ax in axes[0]:
        ax.set_xlabel("number of grains N")
        ax.set_ylabel(r"dimensionless acceleration $\Gamma = A(2\pi f)^2/g$")
    for ax in axes[0, ::views]:
        ax.set_xticks(sizes)
    handles = [Patch(color=c, label=f"most probable: {m}") for c, m in zip(COLOURS, MODES)]
    handles += [Line2D([], [], color="k", label="P(PRM or CRM) = 1/2"),
                Line2D([], [], color="k", ls="--", label="P(CRM) = 1/2"),
                Line2D([], [], color="m", ls=":", label="paper's protocol: NRM | PRM | CRM"),
                Patch(facecolor="white", edgecolor="0.35", hatch="////", lw=0, label="most replicas unresolved")]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=6.5)
    replicas = int(np.nanmax(states["replicas"].values))
    numerals = "states found" if views == 1 else "states found; beside, the most occupied level n"
    fig.suptitle(f"Resonant modes of chains of N grains, $\\phi$ = {phi:g}, {plural(replicas, 'replica')} a point "
                 f"(faded: the mode holds fewer of them, or less of the time; numerals: {numerals})")
    return fig


def long_runs(occupation, phi, f) -> str:
    """'2 runs of 5000 periods' a point at (phi, f): the most either holds."""
    one = occupation.sel(phi=phi, f=f)
    runs, periods = int(np.nanmax(one["runs"].values)), int(np.nanmax(one["run_periods"].values))
    return f"{plural(runs, 'run')} of {periods} periods"
