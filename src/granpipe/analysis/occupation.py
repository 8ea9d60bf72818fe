"""States along a run of any length, and their occupation and residence times.

At N = 5 the locked states are metastable: a run sits on a flat energy
plateau E_t = n E_1 for hundreds to thousands of periods and then jumps
(SPEC section 3c). This module reads a run as a sequence of blocks of
:data:`BLOCK_PERIODS` periods, gives each block a level, joins equal levels
into spans (:func:`detect_states`), and turns K runs of a point into the
statistics of each level (:func:`point_statistics`) and a sweep of points
into one Dataset (:func:`occupation_dataset`, results/sweeps/occupation.nc).

**A block's level** uses the rule of :mod:`granpipe.analysis.modes` on the
block's periods: both walls phase-locked (impact presence >= LOCK_MIN_PRESENCE
and resultant >= LOCK_MIN_RESULTANT) and x = mean E_t / E_1 within
:data:`LEVEL_TOLERANCE` of an integer n in 1..N gives level n; no lock at
either wall gives level 0 (disordered, NRM); a lock at both walls with x
between two integers is *unresolved* (:data:`UNRESOLVED`): a block that
straddles a jump, or a state that is not one of the plateaus. A block with
unrecorded impacts (``integration.transient_periods``) or inside
``skip_periods`` is *transient* (:data:`TRANSIENT`). The block's impact
pattern (most frequent count per wall) is kept as evidence.

**Why 25 periods a block** (measured on 18 runs of 10,000 periods at N = 5,
phi = 0.5, f = 50 Hz, Gamma 17, 21 and 25, replicas 0-5 of seed 20261216;
tests/test_occupation.py keeps the synthetic part of this):

* the level noise: within a plateau, per-period E_t / E_1 scatters by
  s.d. 0.05-0.08 about n (0.12 at n = 1); over the 25-period blocks read as a
  level, the median |x - n| is 0.005 and the 99th percentile 0.18 (mostly
  blocks beside a jump, and the n = 1 plateau, 0.13 above 1), all below the
  tolerance 0.25, which still calls a block half in one level and half in
  the next (x = n + 1/2) unresolved. Unresolved blocks were 0.7 / 1.0 / 1.5
  / 2.4 % of the time at 10 / 25 / 50 / 100 periods a block;
* the phase lock: random phases over m periods give a resultant of about
  1/sqrt(m), 0.2 at m = 25, far below 0.9; at m = 10 it is 0.32, and chance
  locks of disordered blocks become likely over 10^4 blocks;
* the time resolution: a block that straddles a jump is unresolved or
  misread, so each switch costs up to one block. The same 18 runs give 165
  / 88 / 83 / 78 switches at 10 / 25 / 50 / 100 periods a block: at 10,
  36 blocks inside locked plateaus fail the lock test (over 10 periods one
  missed or stray impact moves the presence by 10 %), each adding two
  switches that are not there; from 25 on the count is stable, and longer blocks only lose the shortest
  dwells. 25 periods is a fifth of the shortest mean residences measured
  (about 150 periods, N = 10). tests/test_occupation.py measures the
  misread fraction of time against block length on synthetic hopping series.

**Spans**: consecutive blocks of one level form a span; an unresolved gap of
at most :data:`MAX_GAP_BLOCKS` blocks between two spans of the same level is
a flicker and joins them. A span is censored where the run's analysed part
starts or ends inside it. Streaming: the blocks are reduced
:data:`CHUNK_BLOCKS` at a time from slices of the run's variables, so a long
run (or a lazily opened file) is read once and never copied whole.

**Statistics per level** over K runs of a point (:func:`point_statistics`;
levels 0..N, 0 the disordered state):

* occupation: the fraction of the analysed time in the level (unresolved
  time is its own share, so the shares sum to 1), with a 95 % percentile
  interval from a block bootstrap over runs and time: runs drawn with
  replacement, and within each a circular-block resample of its blocks
  with bootstrap blocks of ``max(1000 periods, 2 x the mean time between
  switches)``, so that a bootstrap block holds several dwells (Kuensch 1989:
  the block must outlast the correlation); without a switch, a block is
  the whole run and only the runs are resampled. Circular (Politis and
  Romano 1992: a block may wrap from the run's end to its start) because a
  moving block that must fit inside the run covers the run's first and last
  block-length far less often than its middle: a level seen only near a
  run's end came out low in every replicate, and its interval could
  exclude the estimate itself (tests/test_occupation.py);
* mean residence time: the exponential maximum-likelihood estimate with
  censoring, tau = (time in the level) / (exits seen); the first span's
  truncated start is harmless by the exponential's lack of memory, a span
  cut by the run's end adds time and no exit. Its 95 % interval is the exact
  (Garwood) Poisson interval on the exit count: tau in
  [T / q(d + 1, 0.975), T / q(d, 0.025)], q(k, p) the p quantile of a
  Gamma(k, 1) variable (:func:`gamma_quantile`); with no exit (d = 0) the
  one-sided 95 % lower bound T / ln(20) is what the data say;
  Dwells shorter than about 1.5 blocks are not seen, which joins the two
  dwells around them (the missed-events problem of ion-channel records,
  Colquhoun and Hawkes): tau of level a comes out about exp(1.5 B / tau_b)
  too long, tau_b the residence of the level it visits. On synthetic
  exponential dwells (tests/test_occupation.py) that is +13-16 % at dwells
  of 250-400 periods and +1-11 % at 800-1000 periods (N = 5's), where the
  interval still covers the truth in over 90 % of draws;
* the Kaplan-Meier survival of the dwells (:func:`kaplan_meier`) as a check
  that needs no exponential;
* switches per 1000 periods and the transition counts (from -> to);
* ``no_switch``: no run switched; the lifetime lower bound then applies.

Outputs of :func:`occupation_dataset` (... = Gamma, phi, N, f; ``level`` 0..max N,
NaN above a point's N and where no run supplies a point):

==========================  ========================  =====  ===========================================
name                        dims                      units  meaning
==========================  ========================  =====  ===========================================
occupation[_low, _high]     (..., level)              1      fraction of the time in the level, 95 % CI
occupation_cumulative_*     (..., level)              1      CI of the summed occupation of 0..level
unresolved_time_fraction    (...)                     1      time in no level (blocks across a jump)
mean_level[_low, _high]     (...)                     1      time-averaged n over the resolved time, 95 % CI
time_in_level, level_exits  (..., level)              1      exposure [periods] and exits seen
level_spans                 (..., level)              1      dwells seen, censored ones included
residence_time[_low, _high] (..., level)              1      mean residence [periods], exact 95 % CI
residence_time_lower_bound  (..., level)              1      one-sided 95 % bound, T / ln 20 at no exit
residence_time_km_median    (..., level)              1      Kaplan-Meier median dwell [periods]
transition_count            (..., level, level_to)    1      switches from -> to
switches, switch_rate       (...)                     1      switches seen; per 1000 periods
no_switch                   (...)                     1      no run switched (1)
runs, analysed_periods      (...)                     1      runs; periods analysed, runs together
run_periods                 (...)                     1      periods of the longest run
bootstrap_block_periods     (...)                     1      the bootstrap's time block
snapshot_fraction           (..., snapshot_period,    1      runs in each level at periods 500 ... 4000
                            level)
snapshot_runs               (..., snapshot_period)    1      runs resolved there (the fractions' denominator)
snapshot_distance           (..., snapshot_period)    1      TV distance of the snapshot to occupation
snapshot_noise              (...)                     1      that distance for K draws of the occupation
paper_protocol_level        (...)                     1      run 0's level at period 1000 (-1: none)
onset_Gamma[_low, _high]    (phi, N, f, level)        1      Gamma where the level first outweighs n - 1
==========================  ========================  =====  ===========================================

:func:`hysteresis_widths` gives ``loop_width`` (continuation_dwell, phi, N, f,
level) and ``loop_area`` (continuation_dwell, phi, N, f) from continuation
sweeps made at several dwells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr

from granpipe.analysis.modes import LOCK_MIN_PRESENCE
from granpipe.analysis.phase import LOCK_MIN_RESULTANT
from granpipe.analysis.sweep import SWEEP_DIMS, grid_axes, grid_index, point_of
from granpipe.variables import OCCUPATION_ONSET_VARIABLES, OCCUPATION_POINT_VARIABLES, make_dataset

BLOCK_PERIODS = 25
"""Periods per block (see the module docstring for the evidence)."""

LEVEL_TOLERANCE = 0.25
"""Largest |E_t / E_1 - n| of a locked block read as level n [E_1]."""

SKIP_PERIODS = 200
"""Periods at a run's start left out as the start-up transient (the issue's
long runs: levels after the first 200 periods). Runs from rest or from a
random start reach their first plateau within 100-200 periods."""

MAX_GAP_BLOCKS = 2
"""Longest unresolved gap [blocks] between two spans of one level that joins them."""

CHUNK_BLOCKS = 4096
"""Blocks reduced per slice of the run (bounds the memory of a long run)."""

UNRESOLVED = -1
"""Level of a locked block whose energy lies between two plateaus."""

TRANSIENT = -2
"""Level of a block in the start-up transient or with unrecorded impacts."""

SNAPSHOT_PERIODS = (500, 1000, 2000, 4000)
"""Periods at which the replicas' states are counted against the occupation (issue 22, goal 3)."""

CONFIDENCE = 0.95
"""Of every interval here (two-sided), and of the one-sided lifetime bound."""
BOOTSTRAP_DRAWS = 1000
MIN_BOOTSTRAP_BLOCK_PERIODS = 1000
"""Shortest time block of the occupation bootstrap [periods] (module docstring)."""


# --- blocks and spans of one run -----------------------------------------------


@dataclass(frozen=True)
class Blocks:
    """One run's blocks: level (block,) int, mean E_t / E_1 (block,),
    most frequent impacts per period (block, wall), and the period the first
    block starts at; block b spans [first_period + b B, first_period + (b + 1) B)."""

    level: np.ndarray
    energy_level: np.ndarray
    count_mode: np.ndarray
    block_periods: int
    first_period: int = 0
    skip_periods: int = SKIP_PERIODS
    tolerance: float = LEVEL_TOLERANCE

    def period_of(self, block: int) -> int:
        return self.first_period + block * self.block_periods


def _block_chunk(level, counts, phases, n_grains: int, tolerance: float) -> tuple[np.ndarray, ...]:
    """Levels of (blocks, B) arrays: level (blocks, B), counts and phases (blocks, B, wall)."""
    recorded = (counts >= 0).all(axis=(1, 2))
    presence = (counts > 0).mean(axis=1)                                   # (blocks, wall)
    angle = 2.0 * np.pi * phases
    finite = np.isfinite(phases)
    cos = np.where(finite, np.cos(np.where(finite, angle, 0.0)), 0.0).sum(axis=1)
    sin = np.where(finite, np.sin(np.where(finite, angle, 0.0)), 0.0).sum(axis=1)
    hits = np.maximum(finite.sum(axis=1), 1)
    resultant = np.hypot(cos, sin) / hits
    locked = ((presence >= LOCK_MIN_PRESENCE) & (resultant >= LOCK_MIN_RESULTANT)).all(axis=1)
    x = level.mean(axis=1)
    n = np.clip(np.rint(np.nan_to_num(x)), 1, n_grains)
    on_plateau = np.abs(x - n) <= tolerance
    out = np.where(locked, np.where(on_plateau, n, UNRESOLVED), 0).astype(np.int64)
    out[~np.isfinite(x)] = UNRESOLVED
    out[~recorded] = TRANSIENT
    clipped = np.clip(counts, 0, None)
    count_mode = np.stack([np.array([np.bincount(c).argmax() for c in clipped[:, :, w]]) if len(clipped)
                           else np.zeros(0, dtype=np.int64) for w in range(counts.shape[2])], axis=1)
    return out, x, count_mode


def block_levels(energy_level, impact_count, largest_impact_phase, n_grains: int,
                 block_periods: int = BLOCK_PERIODS, skip_periods: int = SKIP_PERIODS,
                 tolerance: float = LEVEL_TOLERANCE, first_period: int = 0) -> Blocks:
    """Each block's level from a run's per-period records: E_t / E_1 (period,),
    impact counts and largest-impact phases (period, wall). Numpy arrays or
    xarray DataArrays (sliced a chunk at a time, so a lazily opened file is
    read once). Periods past the last whole block are left out."""
    _check_positive_int("block_periods", block_periods)
    if not 0.0 < tolerance < 0.5:
        raise ValueError(f"tolerance = {tolerance!r}: must lie in (0, 0.5) [E_1]")
    periods = int(np.shape(energy_level)[0])
    n_blocks = periods // block_periods
    parts = []
    for b0 in range(0, n_blocks, CHUNK_BLOCKS):
        b1 = min(n_blocks, b0 + CHUNK_BLOCKS)
        p0, p1 = b0 * block_periods, b1 * block_periods
        shape = (b1 - b0, block_periods)
        parts.append(_block_chunk(np.asarray(energy_level[p0:p1], float).reshape(shape),
                                  np.asarray(impact_count[p0:p1]).astype(np.int64).reshape(shape + (-1,)),
                                  np.asarray(largest_impact_phase[p0:p1], float).reshape(shape + (-1,)),
                                  n_grains, tolerance))
    if parts:
        level, x, count_mode = (np.concatenate(p) for p in zip(*parts))
    else:
        level, x, count_mode = np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2), np.int64)
    skipped = math.ceil(skip_periods / block_periods)
    level[:skipped] = TRANSIENT
    return Blocks(level=level, energy_level=x, count_mode=count_mode, block_periods=block_periods,
                  first_period=first_period, skip_periods=skip_periods, tolerance=tolerance)


def _check_positive_int(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} = {value!r}: must be an integer >= 1")


def fill_flickers(level: np.ndarray, max_gap_blocks: int = MAX_GAP_BLOCKS) -> np.ndarray:
    """``level`` with each unresolved gap of at most ``max_gap_blocks`` between
    two blocks of one level set to that level."""
    out = np.array(level, copy=True)
    runs = _runs(out)
    for i in range(1, len(runs) - 1):
        value, start, end = runs[i]
        before, after = runs[i - 1][0], runs[i + 1][0]
        if value == UNRESOLVED and end - start <= max_gap_blocks and before == after and before >= 0:
            out[start:end] = before
    return out


def _runs(level: np.ndarray) -> list[tuple[int, int, int]]:
    """(value, start, end) of each run of equal values, in blocks."""
    if level.size == 0:
        return []
    edges = np.flatnonzero(np.diff(level)) + 1
    starts = np.r_[0, edges]
    ends = np.r_[edges, level.size]
    return [(int(level[a]), int(a), int(b)) for a, b in zip(starts, ends)]


@dataclass(frozen=True)
class Spans:
    """A run's spans in periods [start, end): level (span,), -1 unresolved,
    -2 transient; ``exit_seen``: the span ends in a switch to another level
    (after at most an unresolved gap), not at the run's end; the first
    analysed span is left-censored, the last right-censored."""

    level: np.ndarray
    start: np.ndarray
    end: np.ndarray
    exit_seen: np.ndarray
    to_level: np.ndarray        # the level switched to, -1 where no exit was seen

    @property
    def periods(self) -> np.ndarray:
        return self.end - self.start


def spans_of(blocks: Blocks, max_gap_blocks: int = MAX_GAP_BLOCKS) -> Spans:
    """The run's spans: flickers filled, runs of one level joined, each span's exit."""
    level = fill_flickers(blocks.level, max_gap_blocks)
    runs = _runs(level)
    states = [i for i, (v, _, _) in enumerate(runs) if v >= 0]
    to = np.full(len(runs), -1, dtype=np.int64)
    for here, there in zip(states, states[1:]):
        if runs[there][0] != runs[here][0]:
            to[here] = runs[there][0]
    b = blocks.block_periods
    return Spans(level=np.array([r[0] for r in runs], dtype=np.int64),
                 start=np.array([blocks.period_of(r[1]) for r in runs], dtype=np.int64),
                 end=np.array([blocks.first_period + r[2] * b for r in runs], dtype=np.int64),
                 exit_seen=to >= 0, to_level=to)


@dataclass(frozen=True)
class RunStates:
    """One run read as blocks and spans."""

    blocks: Blocks
    spans: Spans

    @property
    def analysed_blocks(self) -> np.ndarray:
        """Levels of the blocks after the transient, flickers filled."""
        level = fill_flickers(self.blocks.level)
        return level[level != TRANSIENT]

    def level_at(self, period: int) -> int:
        """The level of the block holding ``period`` (TRANSIENT before the run's blocks or past them)."""
        b = (period - self.blocks.first_period) // self.blocks.block_periods
        if not 0 <= b < self.blocks.level.size:
            return TRANSIENT
        return int(fill_flickers(self.blocks.level)[b])


def detect_states(run: xr.Dataset, energy_scale_J: float | None = None, **options) -> RunStates:
    """A run's blocks and spans (a Dataset of :func:`granpipe.simulate.simulate`,
    or one replica of a study's Dataset). ``energy_scale_J``: E_1, by default the
    master-equation energy of one resonant grain of the run's scene; ``options``:
    those of :func:`block_levels` (block_periods, skip_periods, tolerance)."""
    from granpipe.analysis.energy import master_energy_J
    from granpipe.analysis.summary import scene_of

    for name in ("kinetic_energy", "elastic_energy", "impact_count", "largest_impact_phase"):
        if name not in run:
            raise ValueError(f"the run has no {name!r}: simulate it with observables.energy and "
                             "observables.impacts on")
    scene = scene_of(run)
    e_1 = master_energy_J(scene, 1) if energy_scale_J is None else energy_scale_J
    level = _EnergyLevel(run, e_1)
    first = int(run["period"].values[0]) if "period" in run.coords else 0
    blocks = block_levels(level, run["impact_count"], run["largest_impact_phase"], scene.grains.N,
                          first_period=first, **options)
    return RunStates(blocks=blocks, spans=spans_of(blocks))


class _EnergyLevel:
    """(kinetic + elastic) / E_1 of a run, computed per slice (no whole-run copy)."""

    def __init__(self, run: xr.Dataset, e_1: float):
        self.run, self.e_1 = run, e_1
        self.shape = (run.sizes["period"],)

    def __getitem__(self, where: slice) -> np.ndarray:
        kinetic = np.asarray(self.run["kinetic_energy"][where])
        return (kinetic + np.asarray(self.run["elastic_energy"][where])) / self.e_1


def states_of_replicas(study: xr.Dataset, **options) -> list[RunStates]:
    """:func:`detect_states` of each replica of a Dataset with a ``replica`` dimension
    (the runs of one point), or of the one run of a Dataset without it."""
    if "replica" not in study.dims:
        return [detect_states(study, **options)]
    return [detect_states(study.isel(replica=r), **options) for r in range(study.sizes["replica"])]


# --- statistics over K runs ------------------------------------------------------


def gamma_quantile(shape: int, probability: float) -> float:
    """The ``probability`` quantile of a Gamma(shape, 1) variable, integer shape >= 1,
    by bisection on P(X <= x) = P(Poisson(x) >= shape) (closed form for integer shape)."""
    if shape < 1:
        raise ValueError(f"shape = {shape!r}: must be an integer >= 1")
    if not 0.0 < probability < 1.0:
        raise ValueError(f"probability = {probability!r}: must lie in (0, 1)")
    j = np.arange(shape)
    log_factorial = np.cumsum(np.r_[0.0, np.log(np.arange(1, shape))])

    def cdf(x: float) -> float:
        terms = -x + j * math.log(x) - log_factorial
        top = terms.max()
        return 1.0 - math.exp(top) * np.exp(terms - top).sum()

    low, high = 0.0, shape + 10.0 * math.sqrt(shape) + 40.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if mid <= 0.0 or cdf(mid) < probability:
            low = mid
        else:
            high = mid
        if high - low <= 1e-12 * max(1.0, high):
            break
    return 0.5 * (low + high)


def residence_interval(exposure: float, exits: int,
                       confidence: float = CONFIDENCE) -> tuple[float, float, float, float]:
    """(tau, low, high, one-sided lower bound) [periods] of an exponential dwell from
    the time spent in a state and the exits seen (module docstring); tau and high
    are inf with no exit."""
    if exposure <= 0.0:
        return (math.nan,) * 4
    alpha = 1.0 - confidence
    tau = exposure / exits if exits else math.inf
    low = exposure / gamma_quantile(exits + 1, 1.0 - alpha / 2)
    high = exposure / gamma_quantile(exits, alpha / 2) if exits else math.inf
    bound = exposure / gamma_quantile(exits + 1, confidence)
    return tau, low, high, bound


def kaplan_meier(durations: np.ndarray, observed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kaplan-Meier survival of dwell times: (distinct exit times, S just after each).
    ``observed`` False marks a censored dwell, which leaves the risk set without an exit."""
    durations = np.asarray(durations, float)
    observed = np.asarray(observed, bool)
    times = np.unique(durations[observed])
    at_risk = np.array([(durations >= t).sum() for t in times])
    exits = np.array([((durations == t) & observed).sum() for t in times])
    return times, np.cumprod(1.0 - exits / np.maximum(at_risk, 1))


def km_median(durations: np.ndarray, observed: np.ndarray) -> float:
    """The Kaplan-Meier median dwell: the first exit time where S <= 1/2; NaN if S stays above."""
    times, survival = kaplan_meier(durations, observed)
    below = np.flatnonzero(survival <= 0.5)
    return float(times[below[0]]) if below.size else math.nan


@dataclass(frozen=True)
class PointStatistics:
    """Statistics of levels 0..n_levels-1 over the runs of one point (module docstring)."""

    occupation: np.ndarray            # (level,) fraction of the analysed time
    occupation_low: np.ndarray
    occupation_high: np.ndarray
    cumulative_low: np.ndarray        # (level,) interval of the summed occupation of levels 0..l
    cumulative_high: np.ndarray
    unresolved: float                 # fraction of the analysed time unresolved
    occupation_draws: np.ndarray      # (draw, level) bootstrap replicates, for onsets
    exposure_periods: np.ndarray      # (level,) time in the level
    exits: np.ndarray                 # (level,) exits seen
    residence: np.ndarray             # (level,) tau, inf with no exit
    residence_low: np.ndarray
    residence_high: np.ndarray
    residence_lower_bound: np.ndarray
    residence_km_median: np.ndarray
    spans: np.ndarray                 # (level,) spans (dwells) seen
    transitions: np.ndarray           # (level, level_to) counts
    switches: int
    analysed_periods: int
    runs: int
    run_periods: int                  # the longest run's periods in whole blocks
    bootstrap_block_periods: int

    @property
    def switch_rate_per_1000(self) -> float:
        return 1000.0 * self.switches / self.analysed_periods if self.analysed_periods else math.nan

    @property
    def no_switch(self) -> bool:
        return self.switches == 0


def _one_hot_cumsum(level: np.ndarray, n_levels: int) -> np.ndarray:
    """(blocks + 1, n_levels + 1) cumulative block counts per level, unresolved last."""
    column = np.where(level >= 0, level, n_levels)
    hot = np.zeros((level.size + 1, n_levels + 1))
    hot[np.arange(1, level.size + 1), column] = 1.0
    return np.cumsum(hot, axis=0)


def _bootstrap(runs_levels: list[np.ndarray], n_levels: int, block_blocks: int, draws: int,
               rng: np.random.Generator) -> np.ndarray:
    """(draw, level + unresolved) occupation replicates: runs with replacement, circular
    blocks within each (module docstring): a block from start s takes blocks s..s+length-1
    modulo the run, so that every block of the run is drawn equally often."""
    cums = [_one_hot_cumsum(lv, n_levels) for lv in runs_levels]
    k = len(runs_levels)
    totals = np.zeros((draws, n_levels + 1))
    chosen = rng.integers(0, k, size=(draws, k))
    for r, cum in enumerate(cums):
        blocks = cum.shape[0] - 1
        length = min(block_blocks, blocks)
        pieces = math.ceil(blocks / length)
        picks = (chosen == r).sum(axis=1)                    # how often run r is drawn, per draw
        for times in np.unique(picks[picks > 0]):
            rows = np.flatnonzero(picks == times)
            starts = rng.integers(0, blocks, size=(rows.size, times * pieces))
            ends = starts + length
            wrapped = np.maximum(ends - blocks, 0)             # blocks taken again from the start
            sums = cum[np.minimum(ends, blocks)] - cum[starts] + cum[wrapped]
            totals[rows] += sums.sum(axis=1)
    return totals / totals.sum(axis=1, keepdims=True)


def point_statistics(runs: Sequence[RunStates], n_grains: int, draws: int = BOOTSTRAP_DRAWS,
                     seed: int = 0, confidence: float = CONFIDENCE) -> PointStatistics:
    """Statistics of levels 0..N over the runs of one point (module docstring);
    ``seed`` makes the bootstrap reproducible."""
    if not runs:
        raise ValueError("point_statistics needs at least one run")
    n_levels = n_grains + 1
    levels = [r.analysed_blocks for r in runs]
    block = runs[0].blocks.block_periods
    analysed_blocks = sum(lv.size for lv in levels)
    if analysed_blocks == 0:
        raise ValueError("the runs have no analysed blocks: each is shorter than skip_periods plus one block")
    exposure = np.zeros(n_levels)
    exits = np.zeros(n_levels, dtype=np.int64)
    count = np.zeros(n_levels, dtype=np.int64)
    transitions = np.zeros((n_levels, n_levels), dtype=np.int64)
    durations: list[list[float]] = [[] for _ in range(n_levels)]
    seen: list[list[bool]] = [[] for _ in range(n_levels)]
    for r in runs:
        s = r.spans
        for level, periods, exit_seen, to in zip(s.level, s.periods, s.exit_seen, s.to_level):
            if level < 0:
                continue
            exposure[level] += periods
            count[level] += 1
            durations[level].append(float(periods))
            seen[level].append(bool(exit_seen))
            if exit_seen:
                exits[level] += 1
                transitions[level, to] += 1
    switches = int(exits.sum())
    occupation_all = np.bincount(np.concatenate([np.where(lv >= 0, lv, n_levels) for lv in levels]),
                                 minlength=n_levels + 1) / analysed_blocks
    between = analysed_blocks * block / (switches + len(runs))
    block_blocks = max(MIN_BOOTSTRAP_BLOCK_PERIODS // block, math.ceil(2.0 * between / block))
    if switches == 0:
        block_blocks = max(lv.size for lv in levels)
    reps = _bootstrap(levels, n_levels, max(block_blocks, 1), draws, np.random.default_rng(seed))
    alpha = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(reps[:, :n_levels], [alpha, 100.0 - alpha], axis=0)
    cum_low, cum_high = np.percentile(np.cumsum(reps[:, :n_levels], axis=1), [alpha, 100.0 - alpha], axis=0)
    res = np.array([residence_interval(exposure[k], int(exits[k]), confidence) for k in range(n_levels)])
    km = np.array([km_median(np.array(durations[k]), np.array(seen[k], bool)) if durations[k] else math.nan
                   for k in range(n_levels)])
    return PointStatistics(
        occupation=occupation_all[:n_levels], occupation_low=low, occupation_high=high,
        cumulative_low=cum_low, cumulative_high=cum_high, unresolved=float(occupation_all[n_levels]),
        occupation_draws=reps[:, :n_levels], exposure_periods=exposure, exits=exits,
        residence=res[:, 0], residence_low=res[:, 1], residence_high=res[:, 2],
        residence_lower_bound=res[:, 3], residence_km_median=km, spans=count, transitions=transitions,
        switches=switches, analysed_periods=analysed_blocks * block, runs=len(runs),
        run_periods=max(r.blocks.level.size for r in runs) * block,
        bootstrap_block_periods=int(min(block_blocks, max(lv.size for lv in levels)) * block))


def snapshot_fractions(runs: Sequence[RunStates], n_grains: int,
                       periods: Sequence[int] = SNAPSHOT_PERIODS) -> np.ndarray:
    """(period, level) fraction of the runs in each level 0..N at each period, counted over
    the runs whose level there is resolved; NaN where none is (or the runs are shorter)."""
    out = np.full((len(periods), n_grains + 1), np.nan)
    for i, p in enumerate(periods):
        at = np.array([r.level_at(p) for r in runs])
        at = at[at >= 0]
        if at.size:
            out[i] = np.bincount(at, minlength=n_grains + 1)[: n_grains + 1] / at.size
    return out


def snapshot_resolved_runs(runs: Sequence[RunStates], periods: Sequence[int] = SNAPSHOT_PERIODS) -> np.ndarray:
    """(period,) the number of runs whose level is resolved at each period: the
    denominator of :func:`snapshot_fractions`."""
    return np.array([sum(r.level_at(p) >= 0 for r in runs) for p in periods], dtype=float)


def snapshot_distance(snapshot: np.ndarray, occupation: np.ndarray) -> np.ndarray:
    """Total-variation distance (period,) between the runs' fractions at each snapshot
    period, (period, level), and the long-run occupation (level,) renormalised over the
    resolved time: 0 where the snapshot already says what the long run does, 1 where
    they share nothing."""
    occupation = np.asarray(occupation, float)
    total = np.nansum(occupation)
    if not total > 0:
        return np.full(len(snapshot), np.nan)
    return 0.5 * np.nansum(np.abs(np.asarray(snapshot, float) - occupation / total), axis=1) \
        + np.where(np.isfinite(np.asarray(snapshot, float)).any(axis=1), 0.0, np.nan)


def snapshot_noise(runs: int, occupation: np.ndarray) -> float:
    """The mean total-variation distance that ``runs`` independent draws from ``occupation``
    itself reach (the multinomial's E|p_hat - p| summed, by its normal approximation
    sqrt(2 p (1 - p) / (pi K)) per level, halved): a snapshot of K runs closer than this
    to the occupation cannot be told from it."""
    p = np.asarray(occupation, float)
    total = np.nansum(p)
    if not total > 0:
        return math.nan      # no level read at the point (every block unresolved)
    p = p[np.isfinite(p)] / total
    return float(0.5 * np.sum(np.sqrt(2.0 * p * (1.0 - p) / (math.pi * runs))))


def starts_against_occupation(states: xr.Dataset, occ: xr.Dataset, n_grains: int) -> dict[str, np.ndarray]:
    """How far a state table's starts (granpipe.analysis.states: each replica's level n
    where it was read, the disordered state 0) lie from the long runs' occupation at the
    same points, for one N at the first phi and f of each: per Gamma that both hold, the
    total-variation distance between the resolved starts' levels and the occupation, and
    the distance that as many draws from the occupation itself reach (:func:`snapshot_noise`).
    Arrays ``Gamma``, ``distance``, ``noise``; empty where they share no point."""
    n_of = states["attractor_n_resonant"].values
    both = n_grains in states["N"].values and n_grains in occ["N"].values
    rows = []
    for gamma in [g for g in states["Gamma"].values if g in occ["Gamma"].values] if both else []:
        index = states["replica_attractor"].sel(N=n_grains, Gamma=gamma).isel(phi=0, f=0).values.ravel()
        levels = n_of[index[index >= 0]]
        share = np.nan_to_num(occ["occupation"].sel(N=n_grains, Gamma=gamma).isel(phi=0, f=0).values[: n_grains + 1])
        if levels.size == 0 or share.sum() == 0:
            continue
        starts = np.bincount(levels, minlength=n_grains + 1)[: n_grains + 1] / levels.size
        rows.append((float(gamma), 0.5 * float(np.abs(starts - share / share.sum()).sum()),
                     snapshot_noise(levels.size, share)))
    table = np.array(rows, dtype=float).reshape(-1, 3)
    return {"Gamma": table[:, 0], "distance": table[:, 1], "noise": table[:, 2]}


# --- Goal 3 and 4 helpers ------------------------------------------------------------


def first_crossing(gamma: np.ndarray, difference: np.ndarray) -> float:
    """The first Gamma where ``difference`` turns from <= 0 to > 0, linearly
    interpolated between the two grid points around it; -inf if it is > 0
    already at the first Gamma (the onset lies below the grid); NaN if it never is."""
    gamma, difference = np.asarray(gamma, float), np.asarray(difference, float)
    ok = np.isfinite(difference)
    gamma, difference = gamma[ok], difference[ok]
    above = np.flatnonzero(difference > 0)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return -math.inf
    g0, g1, d0, d1 = gamma[i - 1], gamma[i], difference[i - 1], difference[i]
    return float(g0 + (g1 - g0) * (0.0 - d0) / (d1 - d0))


def onset_gamma(gamma: np.ndarray, occupation: np.ndarray, draws: np.ndarray | None = None,
                confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Onset Gamma of each level n >= 1: where its occupation first exceeds level n - 1's.
    ``occupation`` (Gamma, level); ``draws`` (draw, Gamma, level) bootstrap replicates give
    the percentile interval (NaN without them, or where fewer than half the draws cross).
    Returns (onset, low, high), each (level,), NaN for level 0; -inf marks an onset below
    the grid (:func:`first_crossing`), in an estimate or an interval's end."""
    n_levels = occupation.shape[1]
    onset, low, high = (np.full(n_levels, np.nan) for _ in range(3))
    alpha = 100.0 * (1.0 - confidence) / 2.0
    for n in range(1, n_levels):
        onset[n] = first_crossing(gamma, occupation[:, n] - occupation[:, n - 1])
        if draws is None:
            continue
        per_draw = np.array([first_crossing(gamma, d[:, n] - d[:, n - 1]) for d in draws])
        per_draw = per_draw[np.isfinite(per_draw)]
        if per_draw.size >= draws.shape[0] / 2:
            # inverted_cdf: an order statistic, never an interpolation towards an onset of -inf
            low[n], high[n] = np.percentile(per_draw, [alpha, 100.0 - alpha], method="inverted_cdf")
    return onset, low, high


def loop_widths(gamma: np.ndarray, n_up: np.ndarray, n_down: np.ndarray, n_grains: int) -> tuple[np.ndarray, float]:
    """Hysteresis loop widths per level n = 1..N: the Gamma where the up branch first
    reaches n minus the lowest Gamma the down branch, coming down from the top, keeps
    n or more before it first falls below (NaN where a branch never reaches n); and the
    loop's area, the integral of (n_down - n_up) d Gamma over the finite points
    [Gamma]. ``gamma`` ascending; NaN marks unresolved steps, skipped."""
    gamma = np.asarray(gamma, float)
    n_up, n_down = np.asarray(n_up, float), np.asarray(n_down, float)
    widths = np.full(n_grains + 1, np.nan)
    for n in range(1, n_grains + 1):
        up = np.flatnonzero(n_up >= n)
        down_kept = np.flatnonzero(n_down >= n)
        if up.size == 0 or down_kept.size == 0:
            continue
        top = int(down_kept[-1])
        below = [i for i in range(top, -1, -1) if np.isfinite(n_down[i]) and n_down[i] < n]
        lowest = below[0] + 1 if below else int(np.flatnonzero(np.isfinite(n_down))[0])
        widths[n] = gamma[up[0]] - gamma[lowest]
    both = np.isfinite(n_up) & np.isfinite(n_down)
    gap = (n_down - n_up)[both]
    area = float(np.sum((gap[1:] + gap[:-1]) / 2.0 * np.diff(gamma[both]))) if both.sum() > 1 else math.nan
    return widths, area


def hysteresis_widths(branches_by_dwell: Mapping[float, xr.Dataset]) -> xr.Dataset:
    """Loop widths per level and loop areas against the continuation dwell: each value of
    ``branches_by_dwell`` is a :func:`granpipe.analysis.states.aggregate_states` Dataset of
    continuation sweeps (its ``branch_n_resonant``, (direction, Gamma, phi, N, f)) made
    with that many periods a step; out: ``loop_width`` (dwell, phi, N, f, level) and
    ``loop_area`` (dwell, phi, N, f) [Gamma], NaN where a sweep is missing."""
    if not branches_by_dwell:
        raise ValueError("hysteresis_widths needs the sweeps of at least one dwell")
    dwells = np.array(sorted(branches_by_dwell), dtype=float)
    first = branches_by_dwell[dwells[0]]
    axes = {d: np.unique(np.concatenate([b[d].values for b in branches_by_dwell.values()]))
            for d in ("phi", "N", "f")}
    n_levels = int(axes["N"].max()) + 1
    widths = np.full((len(dwells), len(axes["phi"]), len(axes["N"]), len(axes["f"]), n_levels), np.nan)
    areas = np.full(widths.shape[:-1], np.nan)
    for k, dwell in enumerate(dwells):
        b = branches_by_dwell[dwell]
        for i, phi in enumerate(axes["phi"]):
            for j, n_grains in enumerate(axes["N"]):
                for m, f in enumerate(axes["f"]):
                    if phi not in b["phi"].values or n_grains not in b["N"].values or f not in b["f"].values:
                        continue
                    at = {"phi": phi, "N": n_grains, "f": f}
                    up = b["branch_n_resonant"].sel(direction="up", **at).values
                    down = b["branch_n_resonant"].sel(direction="down", **at).values
                    w, area = loop_widths(b["Gamma"].values, up, down, int(n_grains))
                    widths[k, i, j, m, : len(w)] = w
                    areas[k, i, j, m] = area
    coords = {"continuation_dwell": dwells, **axes, "level": np.arange(n_levels)}
    return make_dataset({"loop_width": widths, "loop_area": areas}, coords, attrs={
        "title": "granpipe hysteresis loop widths against the continuation dwell",
        "scenes_of_first_dwell": first.attrs.get("scenes", "")})


# --- the sweep Dataset -------------------------------------------------------------------

_SWEEP = SWEEP_DIMS


def occupation_dataset(points: Mapping[tuple[float, float, int, float], Sequence[RunStates]],
                       draws: int = BOOTSTRAP_DRAWS, seed: int = 0,
                       snapshot_periods: Sequence[int] = SNAPSHOT_PERIODS,
                       attrs: Mapping[str, object] | None = None) -> xr.Dataset:
    """One Dataset on (Gamma, phi, N, f, level) from the runs of each point, keyed by
    (Gamma, phi, N, f): every variable of the module table, NaN at a point no run
    supplies and for levels above the point's N; onsets per (phi, N, f, level).
    ``seed``: the bootstrap's, offset per point so that points draw independently."""
    if not points:
        raise ValueError("occupation_dataset needs at least one point")
    axes = grid_axes(points)
    n_levels = int(axes["N"].max()) + 1
    grid = tuple(len(axes[d]) for d in _SWEEP)
    shapes = {"level": (n_levels,), "level_to": (n_levels,), "snapshot_period": (len(snapshot_periods),)}
    out = {name: np.full(grid + tuple(d for dim in dims for d in shapes[dim]), np.nan)
           for name, dims, *_ in OCCUPATION_POINT_VARIABLES}
    settings = _block_settings(points)
    draws_at: dict[tuple[int, ...], np.ndarray] = {}
    for k, (point, runs) in enumerate(sorted(points.items())):
        index = grid_index(axes, point)
        n_grains = int(point[2])
        stats = point_statistics(runs, n_grains, draws=draws, seed=seed + k)
        draws_at[index] = stats.occupation_draws
        _fill(out, index, stats, runs, n_grains, snapshot_periods)
    onsets = _onsets(axes, out["occupation"], draws_at, n_levels)
    coords = {**{d: axes[d] for d in _SWEEP}, "level": np.arange(n_levels), "level_to": np.arange(n_levels),
              "snapshot_period": np.array(snapshot_periods)}
    ds = make_dataset({**out, **onsets}, coords, attrs={
        "title": "granpipe occupation and residence times of the resonance levels",
        **settings, "max_gap_blocks": MAX_GAP_BLOCKS, "bootstrap_draws": draws, "bootstrap_seed": seed,
        "confidence": CONFIDENCE,
        "method": "levels of blocks (granpipe.analysis.occupation); residence: exponential MLE with "
                  "censoring and Garwood intervals; occupation: block bootstrap over runs and time",
        **(attrs or {})})
    return ds


def _block_settings(points: Mapping[tuple, Sequence[RunStates]]) -> dict[str, object]:
    """The block settings all runs were read with; runs read differently cannot be pooled."""
    found = {(r.blocks.block_periods, r.blocks.skip_periods, r.blocks.tolerance)
             for runs in points.values() for r in runs}
    if len(found) != 1:
        raise ValueError(f"the runs were read with different (block_periods, skip_periods, tolerance): "
                         f"{sorted(found)}; read them all alike")
    block, skip, tolerance = found.pop()
    return {"block_periods": int(block), "skip_periods": int(skip), "level_tolerance": float(tolerance)}


def _fill(out: dict, index: tuple, stats: PointStatistics, runs: Sequence[RunStates], n_grains: int,
          snapshot_periods: Sequence[int]) -> None:
    k = n_grains + 1
    per_level = {"occupation": stats.occupation, "occupation_low": stats.occupation_low,
                 "occupation_high": stats.occupation_high, "occupation_cumulative_low": stats.cumulative_low,
                 "occupation_cumulative_high": stats.cumulative_high, "time_in_level": stats.exposure_periods,
                 "level_exits": stats.exits, "level_spans": stats.spans, "residence_time": stats.residence,
                 "residence_time_low": stats.residence_low, "residence_time_high": stats.residence_high,
                 "residence_time_lower_bound": stats.residence_lower_bound,
                 "residence_time_km_median": stats.residence_km_median}
    for name, values in per_level.items():
        out[name][index][:k] = values
    out["transition_count"][index][:k, :k] = stats.transitions
    snapshot = snapshot_fractions(runs, n_grains, snapshot_periods)
    out["snapshot_fraction"][index][:, :k] = snapshot
    out["snapshot_runs"][index][:] = snapshot_resolved_runs(runs, snapshot_periods)
    out["snapshot_distance"][index][:] = snapshot_distance(snapshot, stats.occupation)
    out["snapshot_noise"][index] = snapshot_noise(len(runs), stats.occupation)
    resolved = stats.occupation.sum()
    scalars = {"unresolved_time_fraction": stats.unresolved,
               "mean_level": float(np.arange(k) @ stats.occupation / resolved) if resolved else math.nan,
               "switches": stats.switches, "switch_rate": stats.switch_rate_per_1000,
               "no_switch": float(stats.no_switch), "runs": stats.runs, "analysed_periods": stats.analysed_periods,
               "run_periods": stats.run_periods, "bootstrap_block_periods": stats.bootstrap_block_periods,
               "paper_protocol_level": float(max(runs[0].level_at(1000), -1))}
    for name, value in scalars.items():
        out[name][index] = value
    out["mean_level_low"][index], out["mean_level_high"][index] = _mean_level_interval(stats.occupation_draws)


def _mean_level_interval(draws: np.ndarray, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile interval of the mean level over the bootstrap replicates (draw, level)."""
    resolved = draws.sum(axis=1)
    keep = resolved > 0
    if not keep.any():
        return math.nan, math.nan
    means = draws[keep] @ np.arange(draws.shape[1]) / resolved[keep]
    alpha = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(means, [alpha, 100.0 - alpha])
    return float(low), float(high)


def _onsets(axes: Mapping[str, np.ndarray], occupation: np.ndarray, draws_at: Mapping[tuple, np.ndarray],
            n_levels: int) -> dict[str, np.ndarray]:
    """Onset Gamma per (phi, N, f, level), from the points with all Gammas present."""
    shape = (len(axes["phi"]), len(axes["N"]), len(axes["f"]), n_levels)
    out = {name: np.full(shape, np.nan) for name, *_ in OCCUPATION_ONSET_VARIABLES}
    gamma = axes["Gamma"]
    for i, j, m in np.ndindex(shape[:3]):
        have = [g for g in range(len(gamma)) if (g, i, j, m) in draws_at]
        if len(have) < 2:
            continue
        occ = occupation[have, i, j, m]
        n_draws = min(draws_at[(g, i, j, m)].shape[0] for g in have)
        draws = np.stack([draws_at[(g, i, j, m)][:n_draws] for g in have], axis=1)
        pad = n_levels - draws.shape[2]
        draws = np.pad(draws, ((0, 0), (0, 0), (0, pad)), constant_values=np.nan)
        onset, low, high = onset_gamma(gamma[have], occ, draws)
        for name, values in zip(("onset_Gamma", "onset_Gamma_low", "onset_Gamma_high"), (onset, low, high)):
            out[name][i, j, m] = values
    return out


def occupation_from_runs(runs: Iterable[xr.Dataset], **options) -> xr.Dataset:
    """:func:`occupation_dataset` of run Datasets (each a run, or a point's runs on a
    ``replica`` dimension), grouped by their point; ``options`` go to :func:`detect_states`."""
    points: dict[tuple[float, float, int, float], list[RunStates]] = {}
    for run in runs:
        points.setdefault(point_of(run), []).extend(states_of_replicas(run, **options))
    return occupation_dataset(points)


DETECT_VARIABLES = ("kinetic_energy", "elastic_energy", "impact_count", "largest_impact_phase")
"""The variables of a run that :func:`detect_states` reads."""


def occupation_from_references(refs: Iterable[str], draws: int = BOOTSTRAP_DRAWS, seed: int = 0,
                               attrs: Mapping[str, object] | None = None, **options) -> xr.Dataset:
    """:func:`occupation_dataset` of the runs ``file::name`` of a study's batch files
    (granpipe.batchfile), each file loaded once and each run unpacked with only
    :data:`DETECT_VARIABLES`, read as blocks and dropped before the next: the
    memory of the workflow's ``aggregate_occupation`` is one batch file, not a
    study. ``options``: those of :func:`detect_states` (block_periods, skip_periods)."""
    from granpipe import batchfile

    by_file: dict[str, list[str]] = {}
    for ref in refs:
        path, name = batchfile.split_reference(ref)
        if name is None:
            raise ValueError(f"{ref}: not a run of a batch file (file::name)")
        by_file.setdefault(str(path), []).append(name)
    points: dict[tuple[float, float, int, float], list[RunStates]] = {}
    for path, names in by_file.items():    # one file at a time: each loaded once
        for name in names:
            run = batchfile.open_run(path, name, variables=DETECT_VARIABLES)
            points.setdefault(point_of(run), []).append(detect_states(run, **options))
    return occupation_dataset(points, draws=draws, seed=seed, attrs=attrs)
