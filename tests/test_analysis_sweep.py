"""Sweep aggregation (granpipe.analysis.aggregate) on synthetic summaries."""

import numpy as np
import pytest

from granpipe.analysis import aggregate, fit_phase_vs_gamma, summarize_run
from granpipe.analysis.sweep import final_state_shown, final_state_view
from test_analysis_synthetic import disordered_block, locked_block, synthetic_run, synthetic_scene


def summary(Gamma, N, locked_n=None, seed=0):
    rng = np.random.default_rng(seed)
    scene = synthetic_scene(N=N, Gamma=Gamma, periods=200)
    block = disordered_block(rng, 200, scene) if locked_n is None else locked_block(rng, 200, locked_n, scene)
    return summarize_run(synthetic_run(scene, *block), window=(50, 200), energy_window=(150, 200))


@pytest.fixture(scope="module")
def sweep():
    return aggregate([summary(5.0, 2), summary(20.0, 2, locked_n=2, seed=1),
                      summary(20.0, 3, locked_n=1, seed=2)])


def test_points_land_on_their_coordinates(sweep):
    assert sweep["Gamma"].values.tolist() == [5.0, 20.0] and sweep["N"].values.tolist() == [2, 3]
    at = dict(phi=0.5, f=50.0)
    assert sweep["mode"].sel(Gamma=20.0, N=2, **at).item() == "CRM"
    assert sweep["n_resonant"].sel(Gamma=20.0, N=3, **at).item() == 1
    assert sweep["n_resonant"].sel(Gamma=5.0, N=2, **at).item() == 0
    assert sweep["mean_impact_phase"].dims == ("Gamma", "phi", "N", "f", "wall")


def test_missing_combinations_are_nan_not_zero(sweep):
    missing = sweep.sel(Gamma=5.0, N=3, phi=0.5, f=50.0)
    for name in ("n_resonant", "E_t", "mode_index", "window_spans_switch"):
        assert np.isnan(missing[name].values).all(), name
    assert missing["mode"].item() == ""
    assert "state" not in sweep.dims and "segment" not in sweep.dims
    assert sweep["E_t"].attrs["units"] == "J"


def test_duplicate_points_are_refused():
    s = summary(5.0, 2)
    with pytest.raises(ValueError, match="share the sweep point"):
        aggregate([s, s])


def test_fit_runs_on_an_aggregated_sweep(sweep):
    fit = fit_phase_vs_gamma(sweep)
    # only one locked point per (N): a line needs two
    assert np.isnan(fit["phase_fit_slope"].values).all()
    assert fit["phase_fit_points"].sel(N=2, phi=0.5, f=50.0).values.tolist() == [1, 1]


def switching_summary(Gamma, N, seed=3):
    """A run disordered for 100 periods, then locked with n = 1: its window spans the switch."""
    rng = np.random.default_rng(seed)
    scene = synthetic_scene(N=N, Gamma=Gamma, periods=300)
    blocks = disordered_block(rng, 100, scene), locked_block(rng, 200, 1, scene)
    counts, phases, energy = (np.concatenate(pair) for pair in zip(*blocks))
    return summarize_run(synthetic_run(scene, counts, phases, energy), window=(20, 300),
                         energy_window=(250, 300))


def test_final_state_view_shows_the_final_state_where_the_window_spans_a_switch():
    sweep = aggregate([summary(5.0, 3), switching_summary(20.0, 3)])
    at = dict(phi=0.5, f=50.0, N=3)
    shown = final_state_shown(sweep).sel(at)
    assert shown.sel(Gamma=20.0).item() and not shown.sel(Gamma=5.0).item()
    assert sweep["n_resonant"].sel(Gamma=20.0, **at).item() == 0  # the mixed window
    n = final_state_view(sweep, "n_resonant").sel(at)
    assert n.sel(Gamma=20.0).item() == 1 and n.sel(Gamma=5.0).item() == 0
    assert final_state_view(sweep, "mode").sel(Gamma=20.0, **at).item() == "PRM"
    assert final_state_view(sweep, "mode_index").sel(Gamma=20.0, **at).item() == 1
    phase = final_state_view(sweep, "mean_impact_phase").sel(Gamma=20.0, **at)
    assert phase.dims == ("wall",) and phase.attrs["units"] == "1"
    np.testing.assert_allclose(phase.values, [0.77, 0.27], atol=0.01)
    e = final_state_view(sweep, "E_t").sel(Gamma=20.0, **at).item()
    assert e == sweep["final_state_E_t"].sel(Gamma=20.0, **at).item()
