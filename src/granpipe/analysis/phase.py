"""Collision phase: circular statistics of impact phases and their fit against Gamma.

Phases are fractions of a drive period, (t f) mod 1, in [0, 1). The walls
move as ``x0 + A sin(2 pi f t)``, so the right wall is at its outermost
position at phase 1/4 and the left wall at 3/4 (:data:`WALL_EXTREME_PHASE`).

=========================  ======================  =====  =============================================
name                       dims                    units  meaning
=========================  ======================  =====  =============================================
phase_fit_intercept        (phi, N, f, wall)       1      intercept of collision phase vs Gamma
phase_fit_slope            (phi, N, f, wall)       1      slope d theta_c / d Gamma
phase_fit_intercept_stderr (phi, N, f, wall)       1      standard error of the intercept
phase_fit_slope_stderr     (phi, N, f, wall)       1      standard error of the slope
phase_fit_points           (phi, N, f, wall)       1      number of sweep points in the fit
phase_fit_Gamma_min/max    (phi, N, f, wall)       1      Gamma range the fit covers
=========================  ======================  =====  =============================================
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from granpipe.analysis.sweep import final_state_view
from granpipe.variables import make_dataset

WALLS = ("left", "right")
WALL_EXTREME_PHASE = {"left": 0.75, "right": 0.25}
"""Phase of each wall's outermost position, the reference of the phase lag."""

LOCK_MIN_RESULTANT = 0.9
"""Impact phases whose resultant length R is below this are not locked to the
drive: such a wall is not locked (granpipe.analysis.modes), and such a sweep
point stays out of the phase fit, its mean phase meaning nothing. Phases
drawn at random over m periods give R of about 1/sqrt(m) (0.1 over 100
periods), while locked runs give R > 0.98 (tests/test_analysis_simulated.py),
so 0.9 sits far from both."""


def circular_mean_phase(phases: np.ndarray) -> tuple[float, float]:
    """Circular mean phase in [0, 1) and resultant length R in [0, 1] of the
    finite entries of ``phases`` [periods]; (NaN, NaN) if there are none.

    R = |mean(exp(2 pi i theta))|: 1 when every phase is the same, about
    1/sqrt(n) for n phases drawn uniformly.
    """
    phases = np.asarray(phases, dtype=float)
    phases = phases[np.isfinite(phases)]
    if phases.size == 0:
        return float("nan"), float("nan")
    z = np.exp(2j * np.pi * phases).mean()
    return float(np.angle(z) / (2 * np.pi) % 1.0), float(abs(z))


def unwrap_about(phase, reference: float):
    """The representative of ``phase`` (mod 1) within half a period of ``reference``:
    a lag past the wall's extreme must not wrap to the other end of [0, 1)."""
    return reference + (np.asarray(phase) - reference + 0.5) % 1.0 - 0.5


def phase_lag(phase, wall: str):
    """Phase after the wall's outermost position, in [-0.5, 0.5) [periods]."""
    return unwrap_about(phase, WALL_EXTREME_PHASE[wall]) - WALL_EXTREME_PHASE[wall]


def linear_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    """Ordinary least squares y = a + b x: (a, b, stderr a, stderr b).

    Standard errors from the residual variance with n - 2 degrees of freedom;
    NaN with fewer than three points (two points fit exactly, no error estimate).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = x.size
    if n < 2:
        return (float("nan"),) * 4
    design = np.column_stack([np.ones(n), x])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    if n < 3:
        return float(coef[0]), float(coef[1]), float("nan"), float("nan")
    residual = y - design @ coef
    sigma2 = residual @ residual / (n - 2)
    cov = sigma2 * np.linalg.inv(design.T @ design)
    return float(coef[0]), float(coef[1]), float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))


def fit_phase_vs_gamma(sweep: xr.Dataset, min_resultant: float = LOCK_MIN_RESULTANT) -> xr.Dataset:
    """Linear fit of the mean collision phase against Gamma, per wall and per
    (phi, N, f) of a sweep from :func:`granpipe.analysis.aggregate`.

    Uses ``mean_impact_phase`` unwrapped about the wall's extreme phase (so a
    left-wall phase of 0.02 counts as 1.02) at the points whose
    ``impact_phase_resultant`` is at least ``min_resultant``; where the window
    spans a state switch, both are the final state's
    (:func:`granpipe.analysis.sweep.final_state_view`), as Fig. 3 plots them.
    Outputs in the module table; NaN where fewer than two (errors: three)
    points qualify.
    """
    phase = final_state_view(sweep, "mean_impact_phase").transpose("Gamma", "phi", "N", "f", "wall")
    resultant = final_state_view(sweep, "impact_phase_resultant").transpose("Gamma", "phi", "N", "f", "wall")
    gamma = sweep["Gamma"].values
    shape = phase.shape[1:]
    out = {name: np.full(shape, np.nan) for name in (
        "phase_fit_intercept", "phase_fit_slope", "phase_fit_intercept_stderr",
        "phase_fit_slope_stderr", "phase_fit_Gamma_min", "phase_fit_Gamma_max")}
    out["phase_fit_points"] = np.zeros(shape, dtype=np.int64)
    for index in np.ndindex(shape):
        wall = str(sweep["wall"].values[index[-1]])
        y = phase.values[(slice(None), *index)]
        r = resultant.values[(slice(None), *index)]
        use = np.isfinite(y) & np.isfinite(r) & (r >= min_resultant)
        if not use.any():
            continue
        fit = linear_fit(gamma[use], unwrap_about(y[use], WALL_EXTREME_PHASE[wall]))
        for name, value in zip(("phase_fit_intercept", "phase_fit_slope",
                                "phase_fit_intercept_stderr", "phase_fit_slope_stderr"), fit):
            out[name][index] = value
        out["phase_fit_points"][index] = int(use.sum())
        out["phase_fit_Gamma_min"][index] = gamma[use].min()
        out["phase_fit_Gamma_max"][index] = gamma[use].max()
    coords = {name: sweep[name].values for name in ("phi", "N", "f", "wall")}
    attrs = {"phase_fit_min_resultant": min_resultant,
             "phase_fit_points_note": "final-state phase where the analysis window spans a state switch",
             "phase_fit_note": "phase unwrapped about the wall's extreme phase "
                               f"({WALL_EXTREME_PHASE}) before fitting"}
    return make_dataset(out, coords, attrs)
