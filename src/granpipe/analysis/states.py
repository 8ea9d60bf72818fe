"""Coexisting states: where each run ends, and the table of attractors per point.

A multistable chain lands in one of several states; which one depends on the
start (SPEC section 3b). The method is global continuation in the manner of
Attractors.jl (Datseris et al.): many starts at each point, each mapped to
the attractor it ends in; the fraction of starts per attractor (the basin
fraction); seeds from the attractors found at the neighbouring points; and
attractors matched across points.

Where a run ends (:func:`run_outcome`) is the state holding its last period
(``final_state_*`` of :func:`granpipe.analysis.summarize_run`). It is
*resolved* only if that state is a steady one (not the start-up transient)
and has lasted at least ``min_state_periods``; otherwise the run is
*unresolved*: a start still in its transient is never a state.

A resolved state is identified by its label (:func:`state_label`): its n and
its impact pattern, the most frequent number of impacts per period at each
wall where that count is regular (in at least LOCK_MIN_COUNT_REGULARITY of
the periods), '~' where it is not. Labels match states across points:
"n3 3|3" at Gamma = 19 and at Gamma = 20 are the same attractor continued.
E_t and the impact phase are the evidence that goes with each label.

Per point (:func:`point_table`) and per sweep (:func:`aggregate_states`):

========================  ======================  =====  ==============================================
name                      dims                    units  meaning
========================  ======================  =====  ==============================================
attractor                 (attractor)             -      state label, the matching key across points
attractor_n_resonant      (attractor)             1      n of the label (0 for the disordered state)
attractor_count           (..., attractor)        1      replicas that end in the state
attractor_fraction        (..., attractor)        1      attractor_count / replicas (basin fraction)
attractor_fraction_low,   (..., attractor)        1      95 % Wilson score interval of the fraction
attractor_fraction_high
attractor_found           (..., attractor)        1      found at the point by a replica, a seed or a
                                                         continuation step (1), or not (0)
attractor_E_t             (..., attractor)        J      mean E_t of the runs that end there
attractor_E_t_over_nE1    (..., attractor)        1      mean E_t / (n E_1); NaN for n = 0
attractor_mean_impact_phase (..., attractor, wall) 1     circular mean of those runs' mean phases
replicas                  (...)                   1      replicas at the point
unresolved_count          (...)                   1      replicas still unresolved at the end
unresolved_fraction       (...)                   1      unresolved_count / replicas
states_found              (...)                   1      distinct states found at the point
coexistence               (...)                   1      more than one state found (1) or not (0)
most_probable_attractor   (...)                   1      index of the state with the largest count
replica_attractor         (..., replica)          1      index of each replica's state; -1 unresolved
replica_E_t               (..., replica)          J      E_t of each replica's final state
replica_n_resonant_count  (..., replica)          1      the count rule's n of that state (-1 unresolved)
rules_disagree            (...)                   1      resolved replicas whose n differs by the rules
========================  ======================  =====  ==============================================

(... = Gamma, phi, N, f.) Fractions count replicas only: seeds and
continuation steps start where an attractor already is, so they find states
but say nothing of basins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
import xarray as xr

from granpipe.analysis.modes import LOCK_MIN_COUNT_REGULARITY, MODES
from granpipe.analysis.phase import WALLS, circular_mean_phase
from granpipe.analysis.sweep import SWEEP_DIMS, grid_axes, grid_index, point_of
from granpipe.variables import make_dataset
from granpipe.workflow.plan import DIRECTIONS

DISORDERED = "disordered"
"""Label of the state with no grain in resonance (NRM): chaotic, but an attractor all the same."""

MIN_STATE_PERIODS = 100
"""Shortest final state [periods] that counts as where a run ended: resonant
states live for hundreds of periods and then may switch (SPEC section 3), so a
state that began just before the run's end is a guess, not an outcome."""

WILSON_Z = 1.959963984540054
"""z of the 95 % two-sided normal quantile, for the Wilson score interval."""

ORIGINS = ("replica", "seed", "continuation")
"""How a run started: a replica's start (counts towards fractions), a seed
from a neighbour's attractor, or a step of a continuation sweep."""


@dataclass(frozen=True)
class Outcome:
    """Where one run ended."""

    label: str                      # "" when unresolved
    n_resonant: int                 # -1 when unresolved
    E_t_J: float
    E_t_over_nE1: float
    mean_impact_phase: np.ndarray   # (wall,) [periods]
    final_state_periods: int
    n_count: int = -1               # the count rule's n of the same state (-1: unresolved)

    @property
    def resolved(self) -> bool:
        return bool(self.label)


def state_label(n_resonant: int, count_mode: Sequence[float], count_regularity: Sequence[float]) -> str:
    """'disordered' for n = 0, else 'n<n> <left>|<right>' with '~' for an irregular wall count."""
    if n_resonant <= 0:
        return DISORDERED
    walls = ["~" if not reg >= LOCK_MIN_COUNT_REGULARITY else str(int(count))
             for count, reg in zip(count_mode, count_regularity)]
    return f"n{int(n_resonant)} {walls[0]}|{walls[1]}"


def label_n(label: str) -> int:
    """n of a state label."""
    return 0 if label == DISORDERED else int(label.split()[0][1:])


def label_order(labels: Iterable[str]) -> list[str]:
    """Distinct labels, the disordered state first, then by n, then by pattern."""
    return sorted(set(labels), key=lambda s: (label_n(s), s != DISORDERED, s))


def run_outcome(summary: xr.Dataset, min_state_periods: int = MIN_STATE_PERIODS) -> Outcome:
    """The state a run ended in, from its summary (module docstring)."""
    final = int(summary["window_final_state"])
    periods = int(summary["final_state_end"]) - int(summary["final_state_start"])
    transient = bool(summary["state_is_transient"].values[final])
    phase = np.asarray(summary["final_state_mean_impact_phase"].values, dtype=float)
    energy = float(summary["final_state_E_t"])
    if transient or periods < min_state_periods:
        return Outcome("", -1, energy, math.nan, phase, periods)
    n = int(summary["final_state_n_resonant"])
    label = state_label(n, summary["state_impact_count_mode"].values[final],
                        summary["state_impact_count_regularity"].values[final])
    return Outcome(label, n, energy, float(summary["final_state_E_t_over_nE1"]), phase, periods,
                   int(summary["final_state_n_resonant_count"]))


def wilson_interval(count: int, total: int, z: float = WILSON_Z) -> tuple[float, float]:
    """Score interval of a binomial fraction count / total; (0, 1) for total = 0."""
    if total <= 0:
        return 0.0, 1.0
    p = count / total
    denom = 1.0 + z * z / total
    centre = (p + z * z / (2 * total)) / denom
    half = z * math.sqrt(p * (1 - p) / total + z * z / (4 * total * total)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _mean_phase(outcomes: list[Outcome]) -> np.ndarray:
    phases = np.array([o.mean_impact_phase for o in outcomes]).reshape(-1, len(WALLS))
    return np.array([circular_mean_phase(phases[:, w])[0] for w in range(len(WALLS))])


def point_table(replicas: Sequence[Outcome], others: Sequence[Outcome] = (),
                labels: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """The per-point variables of the module table (without the leading dims).

    ``replicas`` are the outcomes of the point's replicas in replica order;
    ``others`` those of seeds and continuation steps (they mark states found,
    not fractions); ``labels`` the attractor axis (default: the states found).
    """
    found = {o.label for o in (*replicas, *others) if o.resolved}
    labels = label_order(found) if labels is None else list(labels)
    total = len(replicas)
    table: dict[str, np.ndarray] = {name: np.full(len(labels), math.nan) for name in (
        "attractor_fraction", "attractor_fraction_low", "attractor_fraction_high",
        "attractor_E_t", "attractor_E_t_over_nE1")}
    table["attractor_count"] = np.zeros(len(labels), dtype=np.int64)
    table["attractor_found"] = np.array([label in found for label in labels], dtype=np.int8)
    table["attractor_mean_impact_phase"] = np.full((len(labels), len(WALLS)), math.nan)
    for i, label in enumerate(labels):
        mine = [o for o in replicas if o.label == label]
        table["attractor_count"][i] = len(mine)
        if total:
            table["attractor_fraction"][i] = len(mine) / total
            table["attractor_fraction_low"][i], table["attractor_fraction_high"][i] = wilson_interval(
                len(mine), total)
        evidence = mine or [o for o in others if o.label == label]
        if evidence:
            table["attractor_E_t"][i] = np.mean([o.E_t_J for o in evidence])
            table["attractor_E_t_over_nE1"][i] = np.mean([o.E_t_over_nE1 for o in evidence])
            table["attractor_mean_impact_phase"][i] = _mean_phase(evidence)
    unresolved = sum(not o.resolved for o in replicas)
    counts = table["attractor_count"]
    table.update(
        replicas=np.int64(total), unresolved_count=np.int64(unresolved),
        unresolved_fraction=np.float64(unresolved / total if total else math.nan),
        states_found=np.int64(len(found)), coexistence=np.int8(len(found) > 1),
        most_probable_attractor=np.int64(int(np.argmax(counts)) if counts.size and counts.max() > 0 else -1),
        replica_attractor=np.array([labels.index(o.label) if o.resolved else -1 for o in replicas],
                                   dtype=np.int64),
        replica_E_t=np.array([o.E_t_J for o in replicas]),
        replica_n_resonant_count=np.array([o.n_count for o in replicas], dtype=np.int64),
        rules_disagree=np.int64(sum(o.resolved and o.n_count != o.n_resonant for o in replicas)),
    )
    return table


BRANCH_VARIABLES = ("branch_attractor", "branch_n_resonant", "branch_E_t", "branch_E_t_over_nE1",
                    "branch_mean_impact_phase")


def _origin(summary: xr.Dataset) -> str:
    origin = summary.attrs.get("start_origin", "replica")
    if origin not in ORIGINS:
        raise ValueError(f"summary start_origin = {origin!r}: must be one of {', '.join(ORIGINS)}")
    return origin


def aggregate_states(summaries: Sequence[xr.Dataset],
                     min_state_periods: int = MIN_STATE_PERIODS) -> xr.Dataset:
    """One dataset of the module table on (Gamma, phi, N, f), plus the continuation branches.

    Each summary's attributes say where its run started: ``start_origin``
    (:data:`ORIGINS`; default "replica") with ``replica`` for replicas and
    ``direction`` (:data:`DIRECTIONS`) for continuation steps. The attractor
    axis is every label found anywhere in the sweep, so that a label is the
    same state at every point.
    """
    if not summaries:
        raise ValueError("aggregate_states needs at least one summary")
    outcomes = [(s, run_outcome(s, min_state_periods)) for s in summaries]
    labels = label_order(o.label for _, o in outcomes if o.resolved)
    axes = grid_axes(point_of(s) for s, _ in outcomes)
    by_point: dict[tuple, dict[str, list]] = {}
    for summary, outcome in outcomes:
        entry = by_point.setdefault(point_of(summary), {"replica": [], "other": [], "branch": {}})
        origin = _origin(summary)
        if origin == "replica":
            entry["replica"].append((int(summary.attrs.get("replica", 0)), outcome))
        else:
            entry["other"].append(outcome)
        if origin == "continuation":
            entry["branch"][summary.attrs["direction"]] = outcome
    replicas = max(len(e["replica"]) for e in by_point.values())
    grid = tuple(len(axes[d]) for d in SWEEP_DIMS)
    tables = {}
    for point, entry in by_point.items():
        ordered = [o for _, o in sorted(entry["replica"], key=lambda pair: pair[0])]
        tables[point] = point_table(ordered, entry["other"], labels)
    data = _stack(tables, axes, grid, replicas, len(labels))
    data.update(_branches(by_point, axes, grid, labels))
    coords = {**{d: axes[d] for d in SWEEP_DIMS}, "attractor": np.array(labels, dtype=str),
              "wall": np.array(WALLS), "replica": np.arange(replicas), "direction": np.array(DIRECTIONS)}
    data["attractor_n_resonant"] = np.array([label_n(label) for label in labels], dtype=np.int64)
    attrs = {"title": "granpipe coexisting states",
             "min_state_periods": min_state_periods,
             "state_label_rule": "n and the most frequent impacts per period at each wall ('~': "
                                 f"regular in fewer than {LOCK_MIN_COUNT_REGULARITY:g} of the periods)",
             "fraction_interval": "95 % Wilson score interval",
             "scenes": "[" + ",".join(s.attrs["scene"] for s in summaries) + "]",
             **_replica_window(s for s, _ in outcomes if _origin(s) == "replica")}
    return make_dataset(data, coords, attrs)


def _replica_window(summaries: Iterable[xr.Dataset]) -> dict[str, list[int]]:
    """``replica_analysis_window``: the [start, end) periods over which the replicas
    were read (their summaries' ``analysis_window``), where they all share one: its
    end is the period at which a start's state is counted (the captions say so)."""
    windows = {tuple(int(p) for p in s.attrs["analysis_window"]) for s in summaries if "analysis_window" in s.attrs}
    return {"replica_analysis_window": list(windows.pop())} if len(windows) == 1 else {}


def _stack(tables: dict, axes: dict, grid: tuple, replicas: int, n_labels: int) -> dict[str, np.ndarray]:
    """Per-point tables onto the sweep grid; NaN (index -1) where a point has no value."""
    template = next(iter(tables.values()))
    data = {}
    for name, value in template.items():
        shape = list(np.shape(value))
        if name.startswith("replica_"):
            shape[0] = replicas
        fill = -1 if name in ("replica_attractor", "replica_n_resonant_count",
                              "most_probable_attractor") else math.nan
        out = np.full(grid + tuple(shape), fill, dtype=float if fill != -1 else np.int64)
        for point, table in tables.items():
            v = np.asarray(table[name])
            at = grid_index(axes, point)
            out[at + tuple(slice(0, k) for k in v.shape)] = v
        data[name] = out
    return data


def _branches(by_point: dict, axes: dict, grid: tuple, labels: list[str]) -> dict[str, np.ndarray]:
    shape = (len(DIRECTIONS),) + grid
    data = {"branch_attractor": np.full(shape, -1, dtype=np.int64),
            "branch_n_resonant": np.full(shape, math.nan), "branch_E_t": np.full(shape, math.nan),
            "branch_E_t_over_nE1": np.full(shape, math.nan),
            "branch_mean_impact_phase": np.full(shape + (len(WALLS),), math.nan)}
    for point, entry in by_point.items():
        for direction, outcome in entry["branch"].items():
            at = (DIRECTIONS.index(direction),) + grid_index(axes, point)
            data["branch_E_t"][at] = outcome.E_t_J
            data["branch_mean_impact_phase"][at] = outcome.mean_impact_phase
            if outcome.resolved:
                data["branch_attractor"][at] = labels.index(outcome.label)
                data["branch_n_resonant"][at] = outcome.n_resonant
                data["branch_E_t_over_nE1"][at] = outcome.E_t_over_nE1
    return data


def mode_probabilities(states: xr.Dataset) -> xr.DataArray:
    """P(NRM), P(PRM), P(CRM) at each point: fractions of the replicas summed by mode.

    Dims (Gamma, phi, N, f, mode); unresolved replicas count in the
    denominator, so the three sum to 1 - unresolved_fraction.
    """
    n = states["attractor_n_resonant"]
    chain = states["N"]
    fraction = states["attractor_fraction"].fillna(0.0)
    parts = [fraction.where(n == 0, 0.0), fraction.where((n > 0) & (n < chain), 0.0),
             fraction.where(n >= chain, 0.0)]
    p = xr.concat([part.sum("attractor") for part in parts], dim="mode")
    p = p.where(states["replicas"] > 0)
    return p.assign_coords(mode=list(MODES)).transpose(*SWEEP_DIMS, "mode").rename("mode_probability")


def n_probabilities(states: xr.Dataset) -> xr.DataArray:
    """P(n) at each point for n = 0 .. the largest N: fractions summed by n. Dims (..., n_resonant)."""
    n = states["attractor_n_resonant"]
    fraction = states["attractor_fraction"].fillna(0.0)
    values = range(int(states["N"].max()) + 1)
    p = xr.concat([fraction.where(n == k, 0.0).sum("attractor") for k in values], dim="n_resonant")
    p = p.where(states["replicas"] > 0)
    return p.assign_coords(n_resonant=list(values)).transpose(*SWEEP_DIMS, "n_resonant").rename("n_probability")


def paper_protocol_n(states: xr.Dataset) -> xr.DataArray:
    """n of the state replica 0 (the paper's start) ends in; NaN where it is unresolved."""
    index = states["replica_attractor"].sel(replica=0)
    n = states["attractor_n_resonant"].values
    values = np.where(index.values >= 0, n[np.clip(index.values, 0, None)], np.nan)
    return xr.DataArray(values, dims=index.dims, coords=index.coords).rename("paper_protocol_n")
