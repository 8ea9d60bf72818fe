"""Per-run summary: window statistics, detected states and segments, mode,
collision phase, energy and contact durations in one Dataset.

Outputs of :func:`summarize_run` (walls left, right; periods are indices,
ranges half-open [start, end)):

=================================  ===============  =====  ===========================================
name                               dims             units  meaning
=================================  ===============  =====  ===========================================
n_resonant                         ()               1      grains in resonance over the window (0..N)
mode / mode_index                  ()               -/1    'NRM' / 'PRM' / 'CRM' and its index 0 / 1 / 2
impact_count_mode                  (wall)           1      most frequent impacts per period
impact_count_regularity            (wall)           1      fraction of periods with that count
mean_impact_count                  (wall)           1      mean impacts per period
mean_impact_phase                  (wall)           1      circular mean phase of the largest impact
impact_phase_resultant             (wall)           1      resultant length of those phases
impact_phase_lag                   (wall)           1      mean phase minus the wall's extreme phase
phase_locked                       (wall)           1      the wall passes the locking test
mean_kinetic_energy, ..._elastic_  ()               J      over the energy window
E_t, E_t_over_N2                   ()               J      over the energy window
master_energy, master_energy_n1    ()               J      master equation at n_resonant and at n = 1
E_t_over_nE1                       ()               1      E_t / (n_resonant E_1), NaN for n = 0
transient_end_period               ()               1      first period after the detected transient
n_states, n_switches               ()               1      states detected; switches between steady ones
window_spans_switch                ()               1      the window overlaps more than one state
energy_window_spans_switch         ()               1      the energy window overlaps more than one state
window_final_state                 ()               1      state holding the window's last period
final_state_n_resonant / _mode     ()               1/-    n and mode of that state
final_state_mode_index             ()               1      0 / 1 / 2 of that mode, -1 for the transient
final_state_start, _end            ()               1      period range of that state
final_state_mean_impact_phase      (wall)           1      circular mean phase over that state
final_state_impact_phase_resultant (wall)           1      resultant length over that state
final_state_impact_phase_lag       (wall)           1      mean phase minus the wall's extreme phase
final_state_E_t, ..._over_N2       ()               J      energies over that state
final_state_master_energy          ()               J      master equation at that state's n
final_state_E_t_over_nE1           ()               1      E_t / (n E_1) over that state, NaN for n <= 0
state_start, state_end             (state)          1      period range of each state
state_is_transient                 (state)          1      the state is the start-up transient
state_n_resonant, state_mode       (state)          1/-    n and mode (-1 / 'transient' for the transient)
state_impact_count_mode, ...       (state, wall)    1      the mode diagnostics over the state
state_mean_impact_phase            (state, wall)    1      circular mean phase over the state
state_impact_phase_resultant       (state, wall)    1      resultant length over the state
state_E_t, state_E_t_over_N2, ...  (state)          J      energies over the state
segment_start, segment_end         (segment)        1      change-point segments (PELT, MSER)
segment_state                      (segment)        1      state each segment belongs to
segment_n_resonant, segment_*      (segment[,wall]) 1      each segment's classification and evidence
contact_*                          (contact_kind)   -      durations per kind (see analysis.impacts);
                                                           NaN for a run without episodes
=================================  ===============  =====  ===========================================

The final_state_* variables describe the whole state holding the window's last
period, not its overlap with the window: where ``window_spans_switch`` is set
they, not the window values, say what the run is doing at its end (the figures
show them there, :func:`granpipe.analysis.sweep.final_state_view`).

Consecutive segments with the same n form one state: PELT may also cut where
only the energy or the phase drifts, and those cuts stay visible as segments.
The mode rule and its thresholds are in :mod:`granpipe.analysis.modes`, the
detection methods in :mod:`granpipe.analysis.steady`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import xarray as xr

from granpipe.analysis import energy, impacts, modes, phase, steady
from granpipe.variables import Contents, make_contents
from granpipe.scene import Scene

TRANSIENT_MODE = "transient"

PROVENANCE_ATTRS = ("start_origin", "replica", "replica_seed", "replica_velocity_scale",
                    "replica_start_distribution", "direction", "continuation_step", "seed_state",
                    "seed_Gamma", "seed_replica", "continued_from")
"""Run attributes that say how the run started; a summary keeps them (granpipe.analysis.states)."""


def scene_of(ds: xr.Dataset) -> Scene:
    """The scene a run was made from, as stored in its attributes."""
    return Scene.from_dict(json.loads(ds.attrs["scene"]))


class WindowError(ValueError):
    """A window outside the run; ``name`` is the parameter, ``reason`` what it needs."""

    def __init__(self, name: str, window, reason: str):
        self.name, self.window, self.reason = name, tuple(window), reason
        super().__init__(f"{name} = {self.window!r}: {reason}")


def default_windows(periods: int, first_recorded: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """(window, energy_window) of a run of ``periods`` periods whose impacts are
    recorded from period ``first_recorded``: the second half, [P/2, P), starting
    no earlier than ``first_recorded``, and the last tenth, [P - P/10, P). For
    the paper's 1000-period runs these are its [500, 1000) and [900, 1000)."""
    return (max(periods // 2, first_recorded), periods), (periods - max(1, periods // 10), periods)


def check_window(ds: xr.Dataset, window, name: str, first_allowed: int = 0) -> tuple[int, int]:
    """A window as (start, end) periods; WindowError unless
    first_allowed <= start < end <= the run's length in periods."""
    periods = ds.sizes["period"]
    start, end = (int(w) for w in window)
    if not 0 <= start < end <= periods:
        raise WindowError(name, window, f"needs 0 <= start < end <= {periods}, the run's length in periods")
    if start < first_allowed:
        raise WindowError(name, window, f"starts before period {first_allowed}, the first with recorded "
                                        f"impacts (integration.transient_periods)")
    return start, end


def _classify_range(ds: xr.Dataset, start: int, end: int, n_grains: int,
                    energy_scale_J: float) -> modes.Classification | None:
    """Classification over the recorded periods of [start, end), None if there are none;
    energies in units of ``energy_scale_J`` (E_1)."""
    counts = ds.variables["impact_count"].values[start:end]
    phases = ds.variables["largest_impact_phase"].values[start:end]
    level = steady.chain_energy_J(ds)[start:end] / energy_scale_J
    recorded = (counts >= 0).all(axis=1)
    if not recorded.any():
        return None
    return modes.classify(counts[recorded], phases[recorded], level[recorded], n_grains)


class _Classifier:
    """:func:`_classify_range` over one run, each range classified once: a state
    that is one segment has that segment's range (most do), and the window may be
    one too; classifying is 40 % of a summary's time."""

    def __init__(self, ds: xr.Dataset, n_grains: int, energy_scale_J: float):
        self.ds, self.n_grains, self.energy_scale_J = ds, n_grains, energy_scale_J
        self.done: dict[tuple[int, int], modes.Classification | None] = {}

    def __call__(self, start, end) -> modes.Classification | None:
        key = (int(start), int(end))
        if key not in self.done:
            self.done[key] = _classify_range(self.ds, *key, self.n_grains, self.energy_scale_J)
        return self.done[key]


def _wall_diagnostics(c: modes.Classification | None) -> dict[str, np.ndarray]:
    if c is None:
        nan = np.full(2, np.nan)
        return {"count_mode": nan, "count_regularity": nan, "mean_phase": nan, "resultant": nan,
                "presence": nan, "n_count": -1, "energy_level": np.nan}
    return {"count_mode": c.count_mode, "count_regularity": c.count_regularity,
            "mean_phase": c.mean_phase, "resultant": c.resultant, "presence": c.impact_presence,
            "n_count": c.n_count, "energy_level": c.energy_level}


def _states(segments: steady.Segments, labels: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """State index of each segment and the state edges: a new state starts
    where the segment's n differs from the previous one's."""
    state_of = np.zeros(len(labels), dtype=np.int64)
    for i in range(1, len(labels)):
        state_of[i] = state_of[i - 1] + (labels[i] != labels[i - 1])
    edges = [int(segments.starts[0])] + [int(segments.starts[i]) for i in range(1, len(labels))
                                         if state_of[i] != state_of[i - 1]] + [int(segments.ends[-1])]
    return state_of, np.array(edges, dtype=np.int64)


def _state_containing(edges: np.ndarray, period: int) -> int:
    return int(np.searchsorted(edges, period, side="right") - 1)


def _states_overlapping(edges: np.ndarray, start: int, end: int) -> int:
    return _state_containing(edges, end - 1) - _state_containing(edges, start) + 1


@dataclass(frozen=True)
class _StateTable:
    """The detected states: edges (state + 1,) in periods, and per state its n (-1 for the
    transient), whether it is the transient, its mode; and the state of each segment."""

    edges: np.ndarray
    n: np.ndarray
    transient: np.ndarray
    mode: np.ndarray
    of_segment: np.ndarray

    @property
    def count(self) -> int:
        return len(self.edges) - 1

    def ranges(self):
        return zip(self.edges[:-1], self.edges[1:])


def _state_table(segments: steady.Segments, seg_n: list[int], seg_transient: list[bool],
                 n_grains: int) -> _StateTable:
    state_of, edges = _states(segments, seg_n)
    first_seg_of_state = [int(np.flatnonzero(state_of == s)[0]) for s in range(len(edges) - 1)]
    n = np.array([seg_n[i] for i in first_seg_of_state], dtype=np.int64)
    transient = np.array([seg_transient[i] for i in first_seg_of_state])
    mode = np.array([TRANSIENT_MODE if t else modes.mode_name(k, n_grains) for t, k in zip(transient, n)])
    return _StateTable(edges=edges, n=n, transient=transient, mode=mode, of_segment=state_of)


def _window_variables(ds: xr.Dataset, scene: Scene, window: tuple[int, int], energy_window: tuple[int, int],
                      classify: "_Classifier") -> dict[str, np.ndarray]:
    """The mode, impact and phase diagnostics over the analysis window, energies over the energy window."""
    win = classify(*window)
    data = dict(
        n_resonant=win.n_resonant, n_resonant_count=win.n_count, rules_agree=win.rules_agree,
        energy_level=win.energy_level, impact_presence=win.impact_presence,
        mode=win.mode, mode_index=win.mode_index,
        impact_count_mode=win.count_mode, impact_count_regularity=win.count_regularity,
        mean_impact_count=win.mean_count, mean_impact_phase=win.mean_phase,
        impact_phase_resultant=win.resultant,
        impact_phase_lag=np.array([phase.phase_lag(p, w) for p, w in zip(win.mean_phase, phase.WALLS)]),
        phase_locked=win.locked,
    )
    data.update(energy.energy_stats(ds, scene, *energy_window, win.n_resonant))
    return data


def _switch_variables(segments: steady.Segments, states: _StateTable, window: tuple[int, int],
                      energy_window: tuple[int, int]) -> dict[str, np.ndarray]:
    """Transient, switches, and the state that holds the window's last period."""
    (w0, w1), (e0, e1) = window, energy_window
    final = _state_containing(states.edges, w1 - 1)
    return dict(
        transient_end_period=segments.transient_end, n_states=states.count,
        n_switches=int((~states.transient).sum()) - 1,
        window_spans_switch=_states_overlapping(states.edges, w0, w1) > 1,
        energy_window_spans_switch=_states_overlapping(states.edges, e0, e1) > 1,
        window_final_state=final, final_state_n_resonant=states.n[final],
        final_state_mode=states.mode[final],
        final_state_mode_index=-1 if states.transient[final] else modes.MODES.index(states.mode[final]),
        final_state_start=states.edges[final], final_state_end=states.edges[final + 1],
    )


def _state_variables(ds: xr.Dataset, scene: Scene, states: _StateTable,
                     classify: "_Classifier") -> dict[str, np.ndarray]:
    """The state table: each state's range, n, mode diagnostics and energies."""
    diag = [_wall_diagnostics(classify(a, b)) for a, b in states.ranges()]
    energies = [energy.energy_stats(ds, scene, int(a), int(b), max(int(n), 0))
                for (a, b), n in zip(states.ranges(), states.n)]
    data = dict(
        state_start=states.edges[:-1], state_end=states.edges[1:], state_is_transient=states.transient,
        state_n_resonant=states.n, state_mode=states.mode,
        state_impact_count_mode=np.array([d["count_mode"] for d in diag]),
        state_impact_count_regularity=np.array([d["count_regularity"] for d in diag]),
        state_mean_impact_phase=np.array([d["mean_phase"] for d in diag]),
        state_impact_phase_resultant=np.array([d["resultant"] for d in diag]),
        state_impact_presence=np.array([d["presence"] for d in diag]),
        state_energy_level=np.array([d["energy_level"] for d in diag]),
        state_n_resonant_count=np.where(states.transient, -1, [d["n_count"] for d in diag]),
    )
    data["state_rules_agree"] = data["state_n_resonant_count"] == states.n
    for name in ("mean_kinetic_energy", "mean_elastic_energy", "E_t", "E_t_over_N2",
                 "master_energy", "E_t_over_nE1"):
        values = np.array([s[name] for s in energies])
        if name in ("master_energy", "E_t_over_nE1"):
            values = np.where(states.transient, np.nan, values)  # the transient has no n
        data[f"state_{name}"] = values
    return data


def _final_state_variables(data: dict[str, np.ndarray], final: int) -> dict[str, np.ndarray]:
    """The final state's row of the state table as scalars, which a sweep keeps
    (aggregate drops the state dimension): the values to show for a point whose
    window spans a switch."""
    out = {f"final_state_{name}": data[f"state_{name}"][final] for name in (
        "mean_impact_phase", "impact_phase_resultant", "E_t", "E_t_over_N2",
        "master_energy", "E_t_over_nE1", "n_resonant_count", "rules_agree")}
    out["final_state_impact_phase_lag"] = np.array(
        [phase.phase_lag(p, w) for p, w in zip(out["final_state_mean_impact_phase"], phase.WALLS)])
    return out


def _segment_variables(segments: steady.Segments, seg_class: list, seg_n: list[int],
                       states: _StateTable) -> dict[str, np.ndarray]:
    diag = [_wall_diagnostics(c) for c in seg_class]
    return dict(
        segment_start=segments.starts, segment_end=segments.ends, segment_state=states.of_segment,
        segment_n_resonant=np.array(seg_n, dtype=np.int64),
        segment_impact_count_mode=np.array([d["count_mode"] for d in diag]),
        segment_impact_count_regularity=np.array([d["count_regularity"] for d in diag]),
        segment_impact_phase_resultant=np.array([d["resultant"] for d in diag]),
    )


def _summary_attrs(ds: xr.Dataset, window: tuple[int, int], energy_window: tuple[int, int],
                   penalty_scale: float, min_segment_periods: int, episodes_recorded: bool) -> dict[str, object]:
    return {
        "title": "granpipe run summary",
        "Gamma": ds.attrs["Gamma"], "phi": ds.attrs["phi"], "N": ds.attrs["N"], "f": ds.attrs["f"],
        "scene": ds.attrs["scene"],
        **{name: ds.attrs[name] for name in PROVENANCE_ATTRS if name in ds.attrs},
        "analysis_window": list(window), "energy_window": list(energy_window),
        "lock_min_resultant": modes.LOCK_MIN_RESULTANT,
        "lock_min_count_regularity": modes.LOCK_MIN_COUNT_REGULARITY,
        "lock_min_presence": modes.LOCK_MIN_PRESENCE,
        "mode_rule": "n = round(E_t / E_1) in 1..N where both walls are phase-locked, else 0; "
                     "n_resonant_count: the count rule, for comparison (granpipe.analysis.modes)",
        "changepoint_method": "PELT, l2 cost (as ruptures.KernelCPD linear), penalty_scale * log(P) * sum of feature noise^2",
        "changepoint_penalty_scale": penalty_scale,
        "changepoint_min_segment_periods": min_segment_periods,
        "transient_method": "MSER on the chain energy of the first regime",
        "wall_extreme_phase": json.dumps(phase.WALL_EXTREME_PHASE),
        "contact_durations": "from the run's contact episodes" if episodes_recorded
                             else "not computed: the run recorded no contact episodes (observables.episodes)",
    }


def summarize_run(ds: xr.Dataset, window=None, energy_window=None,
                  penalty_scale: float = steady.PENALTY_SCALE,
                  min_segment_periods: int = steady.MIN_SEGMENT_PERIODS) -> xr.Dataset:
    """Summarise one run (a Dataset from :func:`granpipe.simulate.simulate`).

    ``window`` (mode, impacts, phase, contact durations) and ``energy_window``
    (energies) are [start, end) periods, :func:`default_windows` where None
    (the workflow passes its config's ``analysis``); a window outside the run
    raises :class:`WindowError` naming the parameter and the run's length, and
    ``window`` must also lie where impacts were recorded. Outputs in the module table;
    attributes Gamma, phi, N, f and scene are copied from the run.

    A run recorded without contact episodes (``observables.episodes: false``)
    is summarised all the same: every ``contact_*`` variable is NaN
    (``contact_episodes`` too, since zero would claim none happened) and the
    attribute ``contact_durations`` says why.
    """
    return summary_contents(ds, window, energy_window, penalty_scale, min_segment_periods).to_dataset()


def summary_contents(ds: xr.Dataset | Contents, window=None, energy_window=None,
                     penalty_scale: float = steady.PENALTY_SCALE,
                     min_segment_periods: int = steady.MIN_SEGMENT_PERIODS,
                     scene: Scene | None = None) -> Contents:
    """:func:`summarize_run` as :class:`granpipe.variables.Contents`, for a job that
    stores the summary without needing its Dataset (granpipe.batch); ``scene``: the
    run's scene where the caller holds it (else read from the run's attributes)."""
    scene = scene_of(ds) if scene is None else scene
    n_grains = scene.grains.N
    first = steady.first_recorded_period(ds)
    default_window, default_energy_window = default_windows(ds.sizes["period"], first)
    window = check_window(ds, default_window if window is None else window, "window", first_allowed=first)
    energy_window = check_window(ds, default_energy_window if energy_window is None else energy_window,
                                 "energy_window")
    e_1 = energy.master_energy_J(scene, 1)
    segments = steady.detect_segments(ds, e_1, penalty_scale, min_segment_periods)
    seg_transient = [bool(s == 0 and segments.transient_end > 0) for s in range(len(segments.starts))]
    classify = _Classifier(ds, n_grains, e_1)
    seg_class = [classify(a, b) for a, b in zip(segments.starts, segments.ends)]
    seg_n = [-1 if t else c.n_resonant for t, c in zip(seg_transient, seg_class)]
    states = _state_table(segments, seg_n, seg_transient, n_grains)

    data = _window_variables(ds, scene, window, energy_window, classify)
    data.update(_switch_variables(segments, states, window, energy_window))
    data.update(_state_variables(ds, scene, states, classify))
    data.update(_final_state_variables(data, int(data["window_final_state"])))
    data.update(_segment_variables(segments, seg_class, seg_n, states))
    episodes_recorded = "episode_start" in ds
    data.update(impacts.duration_table(ds, scene, *window) if episodes_recorded
                else impacts.unrecorded_duration_table())

    coords = {"wall": np.array(phase.WALLS), "state": np.arange(states.count),
              "segment": np.arange(len(segments.starts)), "contact_kind": np.array(impacts.CONTACT_KINDS)}
    return make_contents(data, coords, _summary_attrs(ds, window, energy_window, penalty_scale,
                                                      min_segment_periods, episodes_recorded))
