"""Circular statistics and the phase-vs-Gamma fit (granpipe.analysis.phase)."""

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from granpipe.analysis import fit_phase_vs_gamma
from granpipe.analysis.phase import circular_mean_phase, linear_fit, phase_lag, unwrap_about


def test_circular_mean_wraps_through_zero():
    mean, r = circular_mean_phase([0.98, 0.02, np.nan])
    assert min(mean, 1 - mean) < 1e-12  # an arithmetic mean would say 0.5
    assert r == pytest.approx(np.cos(2 * np.pi * 0.02))


def test_resultant_of_uniform_phases_is_small():
    _, r = circular_mean_phase(np.random.default_rng(0).uniform(size=400))
    assert r < 0.15
    assert np.isnan(circular_mean_phase([np.nan])[1])


def test_lag_is_measured_from_each_walls_extreme():
    assert phase_lag(0.02, "left") == pytest.approx(0.27)   # 0.02 is 1.02, after 3/4
    assert phase_lag(0.30, "right") == pytest.approx(0.05)
    assert unwrap_about(0.02, 0.75) == pytest.approx(1.02)


def test_linear_fit_errors_match_scipy():
    rng = np.random.default_rng(1)
    x = np.linspace(10, 40, 12)
    y = 0.9 - 0.004 * x + 0.003 * rng.standard_normal(x.size)
    a, b, sa, sb = linear_fit(x, y)
    ref = stats.linregress(x, y)
    assert (a, b, sa, sb) == pytest.approx((ref.intercept, ref.slope, ref.intercept_stderr, ref.stderr))


def sweep_of(gamma, left, right, resultant):
    """A minimal sweep with the two variables the fit reads."""
    shape = (len(gamma), 1, 1, 1, 2)
    dims = ("Gamma", "phi", "N", "f", "wall")
    phases = np.stack([left, right], axis=-1).reshape(shape)
    return xr.Dataset({"mean_impact_phase": (dims, phases),
                       "impact_phase_resultant": (dims, np.broadcast_to(
                           np.asarray(resultant, float)[:, None], (len(gamma), 2)).reshape(shape))},
                      coords={"Gamma": gamma, "phi": [0.5], "N": [5], "f": [50.0], "wall": ["left", "right"]})


def test_fit_recovers_slope_across_the_wrap_and_skips_unlocked_points():
    gamma = np.arange(10.0, 32.0, 2.0)
    left = (1.05 - 0.005 * gamma) % 1.0           # from 1.0 down to 0.9: crosses 0 / 1
    right = 0.55 - 0.005 * gamma
    resultant = np.full(gamma.size, 0.99)
    left[0], right[0], resultant[0] = 0.4, 0.9, 0.3  # a disordered point: ignored
    fit = fit_phase_vs_gamma(sweep_of(gamma, left, right, resultant)).squeeze()
    np.testing.assert_allclose(fit["phase_fit_slope"].values, [-0.005, -0.005], atol=1e-12)
    np.testing.assert_allclose(fit["phase_fit_intercept"].values, [1.05, 0.55], atol=1e-10)
    assert (fit["phase_fit_points"].values == gamma.size - 1).all()
    assert (fit["phase_fit_Gamma_min"].values == 12.0).all()
    assert (fit["phase_fit_slope_stderr"].values < 1e-10).all()
