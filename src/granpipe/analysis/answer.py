"""The study's answer, in numbers: which states coexist, and is the resonance gradual?

Pure functions of a state table (granpipe.analysis.aggregate_states) at one
(phi, f), each returning plain Python data (lists, dicts, floats) that the
report and the README quote:

* :func:`up_sweep_modes` -- the n along the up sweep, as runs of equal n:
  the order in which modes appear as Gamma rises from one start;
* :func:`coexistence_ranges` -- the Gamma ranges where two or more states
  were found, with each state's mean fraction of the replicas there;
* :func:`states_with_n` -- where a state with a given n was found at all
  (mode I at N = 5 is the paper's open question);
* :func:`paper_minority` -- the points where the paper's protocol (replica 0)
  ends in a state that holds less than half of the replicas;
* :func:`master_equation_per_state` -- E_t / (n E_1) over every resolved state;
* :func:`phase_fit_per_state` -- the impact phase against Gamma, fitted for
  each n separately (granpipe.analysis.phase.linear_fit).

:func:`answer` collects them all for N = 2..N of the table.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from granpipe.analysis.phase import WALL_EXTREME_PHASE, WALLS, linear_fit, unwrap_about
from granpipe.analysis.states import paper_protocol_n

MASTER_TOLERANCE = 0.03
"""E_t / (n E_1) within this of 1 counts as on the master equation (the issue's 3 %)."""


def _at(states: xr.Dataset, n_grains: int) -> dict:
    return {"phi": float(states["phi"].values[0]), "f": float(states["f"].values[0]), "N": n_grains}


def runs_of(values: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index ranges of consecutive equal values."""
    values = np.asarray(values)
    if not values.size:
        return []
    edges = np.flatnonzero(values[1:] != values[:-1]) + 1
    return list(zip(np.r_[0, edges].tolist(), np.r_[edges, values.size].tolist()))


def up_sweep_modes(states: xr.Dataset, n_grains: int, direction: str = "up") -> list[dict]:
    """[{"n", "Gamma_from", "Gamma_to"}] along a continuation sweep, unresolved steps left out."""
    n = states["branch_n_resonant"].sel(direction=direction, **_at(states, n_grains)).values
    gamma = states["Gamma"].values
    ok = np.isfinite(n)
    n, gamma = n[ok], gamma[ok]
    if direction == "down":
        n, gamma = n[::-1], gamma[::-1]
    return [{"n": int(n[a]), "Gamma_from": float(gamma[a]), "Gamma_to": float(gamma[b - 1])}
            for a, b in runs_of(n)]


def coexistence_ranges(states: xr.Dataset, n_grains: int) -> list[dict]:
    """[{"Gamma_from", "Gamma_to", "states": {label: mean fraction}}] over runs of
    consecutive Gamma values at which more than one state was found."""
    at = _at(states, n_grains)
    found = states["states_found"].sel(at).values
    gamma = states["Gamma"].values
    fraction = states["attractor_fraction"].sel(at).values
    labels = states["attractor"].values
    out = []
    for a, b in runs_of(np.nan_to_num(found) > 1):
        if not found[a] > 1:
            continue
        mean = np.nanmean(np.nan_to_num(fraction[a:b]), axis=0)
        seen = states["attractor_found"].sel(at).values[a:b].any(axis=0)
        out.append({"Gamma_from": float(gamma[a]), "Gamma_to": float(gamma[b - 1]),
                    "states": {str(labels[k]): round(float(mean[k]), 3) for k in np.flatnonzero(seen)}})
    return out


def states_with_n(states: xr.Dataset, n_grains: int, n: int) -> dict:
    """Where a state with ``n`` resonant grains was found: the Gammas, by replicas
    (with the largest fraction) and by seeds or sweeps only."""
    at = _at(states, n_grains)
    mine = states["attractor_n_resonant"].values == n
    gamma = states["Gamma"].values
    fraction = np.nan_to_num(states["attractor_fraction"].sel(at).values[:, mine]).sum(axis=1)
    found = np.nan_to_num(states["attractor_found"].sel(at).values[:, mine]).astype(bool).any(axis=1)  # NaN: no such point
    return {"n": n, "found_at_Gamma": gamma[found].tolist(),
            "by_replicas_at_Gamma": gamma[fraction > 0].tolist(),
            "largest_fraction": float(fraction.max()) if fraction.size else 0.0,
            "largest_fraction_at_Gamma": float(gamma[int(np.argmax(fraction))]) if fraction.max() > 0 else math.nan}


def paper_minority(states: xr.Dataset, n_grains: int) -> list[dict]:
    """[{"Gamma", "n", "state", "fraction"}] where replica 0 ends in a state that holds
    less than half of the replicas (fraction over all replicas, unresolved included)."""
    at = _at(states, n_grains)
    index = states["replica_attractor"].sel(replica=0, **at).values
    fraction = states["attractor_fraction"].sel(at).values
    labels = states["attractor"].values
    n = paper_protocol_n(states).sel(at).values
    out = []
    for g, k, nk in zip(states["Gamma"].values, index, n):
        if k < 0:
            continue
        share = float(fraction[list(states["Gamma"].values).index(g), k])
        if share < 0.5:
            out.append({"Gamma": float(g), "n": int(nk), "state": str(labels[k]), "fraction": round(share, 3)})
    return out


def master_equation_per_state(states: xr.Dataset) -> dict:
    """E_t / (n E_1) over every state found with n > 0 at every point: its spread,
    and the share within MASTER_TOLERANCE of 1."""
    ratio = states["attractor_E_t_over_nE1"].where(states["attractor_n_resonant"] > 0).values
    ratio = ratio[np.isfinite(ratio)]
    if not ratio.size:
        return {"states": 0}
    return {"states": int(ratio.size), "mean": float(ratio.mean()), "std": float(ratio.std()),
            "min": float(ratio.min()), "max": float(ratio.max()),
            "within_tolerance": float(np.mean(np.abs(ratio - 1.0) <= MASTER_TOLERANCE)),
            "tolerance": MASTER_TOLERANCE}


def phase_fit_per_state(states: xr.Dataset, n_grains: int) -> list[dict]:
    """[{"n", "wall", "intercept", "slope", "intercept_stderr", "slope_stderr", "points"}]:
    the mean impact phase of the states with each n > 0 against Gamma, per wall."""
    at = _at(states, n_grains)
    phase = states["attractor_mean_impact_phase"].sel(at).values   # (Gamma, attractor, wall)
    gamma = states["Gamma"].values
    n_of = states["attractor_n_resonant"].values
    out = []
    for n in range(1, n_grains + 1):
        for w, wall in enumerate(WALLS):
            x, y = [], []
            for k in np.flatnonzero(n_of == n):
                ok = np.isfinite(phase[:, k, w])
                x += gamma[ok].tolist()
                y += unwrap_about(phase[ok, k, w], WALL_EXTREME_PHASE[wall]).tolist()
            if len(x) < 3:
                continue
            a, b, sa, sb = linear_fit(np.array(x), np.array(y))
            out.append({"n": n, "wall": wall, "intercept": a, "slope": b, "intercept_stderr": sa,
                        "slope_stderr": sb, "points": len(x)})
    return out


def answer(states: xr.Dataset) -> dict:
    """Every number of the module, for each N of the table."""
    per_n = {}
    for n_grains in (int(n) for n in states["N"].values):
        per_n[n_grains] = {
            "up_sweep": up_sweep_modes(states, n_grains, "up"),
            "down_sweep": up_sweep_modes(states, n_grains, "down"),
            "coexistence": coexistence_ranges(states, n_grains),
            "mode_one": states_with_n(states, n_grains, 1),
            "paper_minority": paper_minority(states, n_grains),
            "phase_fit": phase_fit_per_state(states, n_grains),
        }
    window = states.attrs.get("replica_analysis_window")
    return {"phi": float(states["phi"].values[0]), "f": float(states["f"].values[0]),
            "replicas": int(np.nanmax(states["replicas"].values)),
            "read_at_period": None if window is None else int(np.ravel(window)[-1]), "per_N": per_n,
            "master_equation": master_equation_per_state(states)}
