"""Steady state and state switches from the per-period series of a run.

Two well-kept methods, each where it fits:

* **Switches** between stationary regimes: PELT change-point detection
  (Killick, Fearnhead and Eckley 2012) with the least-squares cost,
  :func:`pelt_l2`, the algorithm of ``ruptures.KernelCPD(kernel="linear")``
  step for step in numba (tests/test_changepoints.py checks that both return
  the same change points, and ruptures stays a test dependency), because
  importing ruptures takes 1.4 s, scipy.stats and all, in every workflow
  job; on per-period features
  that are O(1) and jump by about one at a switch: chain energy over E_1 (the master-equation energy of one
  resonant grain), the impact count per wall, and cos / sin of 2 pi times the
  largest-impact phase per wall (0, 0 in a period without an impact). Locking
  moves the cos / sin means from about 0 to the unit circle; n jumping by one
  moves a count and the energy by about one.
  Penalty: ``penalty_scale * log(P) * sum_f max(s_f^2, NOISE_FLOOR^2)`` with
  s_f the noise of feature f, estimated from first differences by the median
  absolute deviation (robust to the switches themselves): a BIC-like penalty
  in the units of the noise, so disordered runs are not cut into pieces and
  quiet locked runs are not cut at their jitter.
* **Transient**: MSER (White 1997, the marginal standard error rule) on the
  chain energy of the first regime: the truncation d <= half its length that
  minimises the standard error of the mean of what is left. The run starts
  from rest, so the energy of its first regime climbs before it settles.
  MSER always returns some d, also on a series that is stationary from its
  first period (a locked run whose energy settles onto its limit cycle at
  1e-14 of itself gets d up to half its length): d is kept only where the
  truncated stretch's mean differs from the rest's by more than
  TRANSIENT_MIN_SHIFT E_1 and by more than 3 standard errors of a d-period
  mean, otherwise the first regime has no transient.

Periods before ``integration.transient_periods`` (impacts unrecorded) are part
of the transient by the scene's own declaration. The transient ends when the
energy settles; a chain that settles before it locks shows the unlocked
stretch as a state of its own (an NRM state followed by the locked one), since
that is a state the chain was in.

Outputs: :class:`Segments` (half-open period ranges), turned into dataset
variables by :mod:`granpipe.analysis.summary`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from granpipe.kernels.compiled import njit  # the package's shared numba cache

PENALTY_SCALE = 3.0
"""Multiplies the BIC-like penalty; larger finds fewer switches."""

MIN_SEGMENT_PERIODS = 10
"""Shortest regime PELT may report [periods]: a state must outlast a few
periods of noise to be a state."""

NOISE_FLOOR = 0.2
"""Smallest noise [feature units] the penalty assumes: locked runs have almost
no jitter, and a penalty near zero would cut them at every wobble."""


TRANSIENT_MIN_SHIFT = NOISE_FLOOR
"""Smallest shift of the mean energy [E_1] that a start-up transient must
remove to count as one: a fifth of what one more resonant grain adds."""


@dataclass(frozen=True)
class Segments:
    """Half-open period ranges [start, end) covering the analysed run.

    ``bounds`` are the segment edges in periods, first = 0, last = run length;
    segment 0 is the transient when ``transient_end > 0`` (and then
    ``bounds[1] == transient_end``).
    """

    bounds: np.ndarray
    transient_end: int

    @property
    def starts(self) -> np.ndarray:
        return self.bounds[:-1]

    @property
    def ends(self) -> np.ndarray:
        return self.bounds[1:]


def first_recorded_period(ds: xr.Dataset) -> int:
    """First period whose impacts were recorded (impact_count >= 0)."""
    recorded = np.flatnonzero((ds.variables["impact_count"].values >= 0).all(axis=1))
    if recorded.size == 0:
        raise ValueError("the run recorded no impacts (all impact_count < 0)")
    return int(recorded[0])


def chain_energy_J(ds: xr.Dataset) -> np.ndarray:
    """Period-averaged kinetic plus elastic energy (period,) [J]."""
    return ds.variables["kinetic_energy"].values + ds.variables["elastic_energy"].values


def period_features(ds: xr.Dataset, energy_scale_J: float) -> np.ndarray:
    """Feature matrix (period, 5): energy / energy_scale_J, impact count per
    wall, cos and sin of 2 pi times the largest-impact phase per wall."""
    angle = 2.0 * np.pi * ds.variables["largest_impact_phase"].values
    cos = np.nan_to_num(np.cos(angle))
    sin = np.nan_to_num(np.sin(angle))
    counts = ds.variables["impact_count"].values.astype(float)
    return np.column_stack([chain_energy_J(ds) / energy_scale_J, counts, cos, sin])


def noise_scale(features: np.ndarray) -> np.ndarray:
    """Per-feature noise from first differences: MAD / (0.6745 sqrt 2), the
    standard deviation of Gaussian noise, untouched by a few jumps."""
    diffs = np.diff(features, axis=0)
    mad = np.median(np.abs(diffs - np.median(diffs, axis=0)), axis=0)
    return mad / (0.6745 * np.sqrt(2.0))


def change_points(features: np.ndarray, penalty_scale: float = PENALTY_SCALE,
                  min_size: int = MIN_SEGMENT_PERIODS) -> np.ndarray:
    """Interior change points (indices into ``features``, sorted) by PELT."""
    n = features.shape[0]
    if n < 2 * min_size:
        return np.array([], dtype=np.int64)
    noise2 = np.maximum(noise_scale(features), NOISE_FLOOR) ** 2
    penalty = penalty_scale * np.log(n) * noise2.sum()
    return pelt_l2(features, penalty, min_size)


def pelt_l2(signal: np.ndarray, penalty: float, min_size: int) -> np.ndarray:
    """Interior change points of ``signal`` (samples, dims) minimising the sum over
    segments of squared deviations from each segment's mean plus ``penalty`` per
    change, segments at least ``min_size`` long: PELT (Killick et al. 2012)."""
    y = np.ascontiguousarray(signal, dtype=float).reshape(len(signal), -1)
    path = _pelt_l2_path(y, float(penalty), int(min_size))
    cuts = []
    end = path[y.shape[0]]
    while end > 0:
        cuts.append(int(end))
        end = path[end]
    return np.array(cuts[::-1], dtype=np.int64)


@njit(cache=True)
def _pelt_l2_path(y, beta, min_size):
    """PELT's path: path[t] is the last change before sample t [index].

    y: float64[samples, dims]. ruptures' ekcpd_pelt_compute (linear kernel)
    line for line, so that both find the same change points: S[s] holds the
    sum of <y_u, y_v> over s <= u, v < t, one column added per sample; the cost
    of y[s:t] is D[t] - D[s] - S[s] / (t - s).
    """
    n, dims = y.shape
    D = np.zeros(n + 1)
    S = np.zeros(n + 1)
    V = np.zeros(n + 1)
    pruning = np.zeros(n + 1)
    path = np.zeros(n + 1, dtype=np.int64)
    s_min = 0
    for t in range(1, n + 1):
        diag = 0.0
        for k in range(dims):
            diag = diag + y[t - 1, k] * y[t - 1, k]
        D[t] = D[t - 1] + diag
        c_r = 0.0
        for s in range(t - 1, s_min - 1, -1):
            dot = 0.0
            for k in range(dims):
                dot = dot + y[s, k] * y[t - 1, k]
            c_r += dot
            S[s] += 2 * c_r - diag
        if t < 2 * min_size:
            V[t] = D[t] - D[0] - S[0] / t + beta
            continue
        s = s_min
        total = V[s] + (D[t] - D[s] - S[s] / (t - s))
        pruning[s] = total
        V[t] = total + beta
        path[t] = s
        for s in range(max(s_min + 1, min_size), t - min_size + 1):
            total = V[s] + (D[t] - D[s] - S[s] / (t - s))
            pruning[s] = total
            if V[t] > total + beta:
                V[t] = total + beta
                path[t] = s
        while pruning[s_min] >= V[t] and s_min < t - min_size + 1:
            s_min += min_size if s_min == 0 else 1
    return path


def mser_truncation(y: np.ndarray) -> int:
    """MSER truncation point d in [0, len(y) // 2]: argmin over d of
    var(y[d:]) / (len(y) - d)."""
    y = np.asarray(y, dtype=float)
    n = y.size
    if n < 4:
        return 0
    # centred, so that mean(y^2) - mean(y)^2 does not cancel: a locked run's
    # energy varies by 1e-14 of itself, below the rounding of an uncentred y^2
    y = y - y.mean()
    candidates = np.arange(n // 2 + 1)
    tail = y[::-1]
    count = np.arange(1, n + 1)
    mean = np.cumsum(tail) / count
    mean_sq = np.cumsum(tail**2) / count
    var = (mean_sq - mean**2)[::-1]          # var(y[d:]) for d = 0..n-1
    stderr2 = var[candidates] / (n - candidates)
    return int(candidates[np.argmin(stderr2)])


def settled_truncation(y: np.ndarray, min_shift: float = TRANSIENT_MIN_SHIFT) -> int:
    """The MSER truncation of y (in units of E_1) where it removes a real
    start-up shift, else 0 (see the module docstring)."""
    y = np.asarray(y, dtype=float)
    d = mser_truncation(y)
    if d == 0:
        return 0
    head, rest = y[:d], y[d:]
    shift = abs(head.mean() - rest.mean())
    return d if shift > max(min_shift, 3.0 * rest.std() / np.sqrt(d)) else 0


def detect_segments(ds: xr.Dataset, energy_scale_J: float, penalty_scale: float = PENALTY_SCALE,
                    min_size: int = MIN_SEGMENT_PERIODS) -> Segments:
    """Transient end and regime switches of a run (see the module docstring)."""
    periods = ds.sizes["period"]
    first = first_recorded_period(ds)
    features = period_features(ds, energy_scale_J)[first:]
    finite = np.isfinite(features).all(axis=1)
    # a run ended by duration_s inside its last period has a NaN energy there
    last = first + int(np.flatnonzero(finite)[-1]) + 1
    cuts = first + change_points(features[: last - first], penalty_scale, min_size)
    first_regime_end = int(cuts[0]) if cuts.size else last
    energy = chain_energy_J(ds)[first:first_regime_end] / energy_scale_J
    transient_end = first + settled_truncation(energy)
    interior = [int(c) for c in cuts if c > transient_end]
    edges = [0] + ([transient_end] if transient_end > 0 else []) + interior + [periods]
    return Segments(bounds=np.array(edges, dtype=np.int64), transient_end=transient_end)
