"""States along long runs, their occupation and residence times (granpipe.analysis.occupation),
on synthetic hopping series with known dwells and on a simulated run that switches."""

import math
import warnings

import numpy as np
import pytest
import scipy.stats

from granpipe.analysis import occupation as occ
from granpipe.analysis.modes import classify

PHASE = {0: 0.3, 1: 0.8}


def hopping_levels(rng, periods: int, taus: dict[int, float], start: int | None = None) -> np.ndarray:
    """A per-period level series hopping among the keys of ``taus``, exponential dwells with
    mean taus[n] [periods], each jump to another level at random; the start level drawn from
    the stationary occupation (tau_n / sum tau) unless given."""
    levels = list(taus)
    weights = np.array([taus[n] for n in levels], float)
    n = start if start is not None else int(rng.choice(levels, p=weights / weights.sum()))
    out = np.empty(periods, dtype=np.int64)
    t = 0
    while t < periods:
        dwell = max(1, int(round(rng.exponential(taus[n]))))
        out[t:t + dwell] = n
        t += dwell
        n = int(rng.choice([m for m in levels if m != n]))
    return out


def records(rng, truth: np.ndarray, noise: float = 0.07):
    """Per-period records of a chain following ``truth``: E_t / E_1 = n + noise, n impacts a
    period at each wall at a fixed phase per wall; level 0 disordered (random phases, 0-3 impacts)."""
    p = truth.size
    level = truth + noise * rng.standard_normal(p)
    counts = np.repeat(truth[:, None], 2, axis=1)
    phases = np.column_stack([PHASE[0] + 0.005 * rng.standard_normal(p), PHASE[1] + 0.005 * rng.standard_normal(p)])
    disordered = truth == 0
    level[disordered] = rng.uniform(0.2, 1.6, disordered.sum())
    counts[disordered] = rng.integers(0, 4, (disordered.sum(), 2))
    phases[disordered] = rng.uniform(0.0, 1.0, (disordered.sum(), 2))
    phases[counts == 0] = np.nan
    return level, counts, phases % 1.0


def run_states(level, counts, phases, n_grains=5, **options) -> occ.RunStates:
    options.setdefault("skip_periods", 0)
    blocks = occ.block_levels(level, counts, phases, n_grains, **options)
    return occ.RunStates(blocks, occ.spans_of(blocks))


def test_block_levels_follow_the_mode_rule_block_by_block():
    """Each locked block's level is modes.classify's n on the block's periods (the reference);
    disordered blocks are 0; a block half in 3 and half in 4 is unresolved."""
    rng = np.random.default_rng(1)
    truth = np.r_[np.full(100, 3), np.full(100, 0), np.full(113, 4), np.full(12, 3), np.full(75, 4)]
    level, counts, phases = records(rng, truth)
    blocks = occ.block_levels(level, counts, phases, 5, block_periods=25, skip_periods=0)
    assert blocks.level.size == len(truth) // 25
    for b, got in enumerate(blocks.level):
        rows = slice(25 * b, 25 * (b + 1))
        reference = classify(counts[rows], phases[rows], level[rows], 5)
        if got >= 0:
            assert got == reference.n_resonant
        else:
            assert got == occ.UNRESOLVED and reference.locked.all()
            assert abs(reference.energy_level - round(reference.energy_level)) > occ.LEVEL_TOLERANCE
    np.testing.assert_array_equal(blocks.level[:8], [3, 3, 3, 3, 0, 0, 0, 0])
    assert blocks.level[12] == occ.UNRESOLVED    # periods 300-325: 13 periods of 4, 12 of 3
    np.testing.assert_array_equal(blocks.count_mode[:4], [[3, 3]] * 4)


def test_spans_start_and_end_where_the_level_jumps():
    rng = np.random.default_rng(2)
    truth = np.r_[np.full(500, 3), np.full(1000, 4), np.full(510, 3)]
    s = run_states(*records(rng, truth)).spans
    resolved = s.level >= 0
    np.testing.assert_array_equal(s.level[resolved], [3, 4, 3])
    assert s.start[resolved].tolist() == [0, 500, 1500]
    assert s.end[resolved].tolist() == [500, 1500, 2000]    # periods past the last whole block dropped
    np.testing.assert_array_equal(s.exit_seen[resolved], [True, True, False])
    np.testing.assert_array_equal(s.to_level[resolved], [4, 3, -1])


def test_a_flicker_of_one_unresolved_block_joins_its_neighbours():
    level = np.array([2, 2, occ.UNRESOLVED, 2, 2, occ.UNRESOLVED, occ.UNRESOLVED, occ.UNRESOLVED, 3])
    np.testing.assert_array_equal(occ.fill_flickers(level, 2), [2, 2, 2, 2, 2, -1, -1, -1, 3])


def test_streaming_over_chunks_changes_nothing(monkeypatch):
    rng = np.random.default_rng(3)
    records_ = records(rng, hopping_levels(rng, 20_000, {2: 400.0, 3: 300.0, 0: 200.0}))
    whole = occ.block_levels(*records_, 5, skip_periods=0)
    monkeypatch.setattr(occ, "CHUNK_BLOCKS", 7)
    chunked = occ.block_levels(*records_, 5, skip_periods=0)
    np.testing.assert_array_equal(whole.level, chunked.level)
    np.testing.assert_array_equal(whole.count_mode, chunked.count_mode)


def test_misread_time_grows_with_the_block_and_is_small_at_25_periods():
    """The fraction of time whose block level is not the true level, on hopping series with
    mean dwells of 150-400 periods: at 10 periods the noise misreads blocks of locked plateaus
    seldom here (the synthetic phases are cleaner than a run's), so the cost that shows is
    the straddling blocks, growing with the block."""
    rng = np.random.default_rng(4)
    truth = hopping_levels(rng, 60_000, {2: 150.0, 3: 400.0, 4: 250.0})
    rec = records(rng, truth)
    misread = {}
    for block in (10, 25, 50, 100):
        lv = occ.fill_flickers(occ.block_levels(*rec, 5, block_periods=block, skip_periods=0).level)
        per_period = np.repeat(lv, block)
        misread[block] = float((per_period != truth[: per_period.size]).mean())
    assert misread[10] < misread[25] < misread[50] < misread[100]
    assert misread[25] < 0.06 and misread[100] > 2 * misread[25]


def test_gamma_quantile_matches_closed_forms_and_scipy():
    for p in (0.025, 0.5, 0.95, 0.975):
        assert occ.gamma_quantile(1, p) == pytest.approx(-math.log(1.0 - p), rel=1e-9)
        for k in (2, 5, 40, 400):
            assert occ.gamma_quantile(k, p) == pytest.approx(scipy.stats.gamma.ppf(p, k), rel=1e-8)
    with pytest.raises(ValueError, match="shape"):
        occ.gamma_quantile(0, 0.5)


def test_residence_interval_without_an_exit_is_the_ln20_bound():
    tau, low, high, bound = occ.residence_interval(9800.0, 0)
    assert tau == math.inf and high == math.inf
    assert bound == pytest.approx(9800.0 / math.log(20.0))
    assert low == pytest.approx(9800.0 / -math.log(0.025))
    tau, low, high, _ = occ.residence_interval(1000.0, 10)
    assert tau == 100.0
    assert low == pytest.approx(1000.0 / scipy.stats.chi2.ppf(0.975, 22) * 2)
    assert high == pytest.approx(1000.0 / scipy.stats.chi2.ppf(0.025, 20) * 2)


def test_kaplan_meier_against_hand_computation():
    # no censoring: the empirical survival function
    times, s = occ.kaplan_meier(np.array([3.0, 1.0, 2.0, 2.0]), np.ones(4, bool))
    np.testing.assert_array_equal(times, [1, 2, 3])
    np.testing.assert_allclose(s, [0.75, 0.25, 0.0])
    # censored at 2 (+): at risk 5, 4, 2 -> S = 4/5, 4/5 * 3/4, then 3/5 * 1/2
    times, s = occ.kaplan_meier(np.array([1.0, 2.0, 2.0, 3.0, 4.0]), np.array([1, 1, 0, 1, 0], bool))
    np.testing.assert_array_equal(times, [1, 2, 3])
    np.testing.assert_allclose(s, [0.8, 0.6, 0.3])
    assert occ.km_median(np.array([1.0, 2.0, 2.0, 3.0, 4.0]), np.array([1, 1, 0, 1, 0], bool)) == 3.0


def _point(rng, taus, runs, periods):
    return [run_states(*records(rng, hopping_levels(rng, periods, taus))) for _ in range(runs)]


def test_the_residence_interval_covers_the_true_dwell_in_most_draws():
    """200 synthetic points (4 runs of 5000 periods, dwells of mean 1000 and 800 periods, as
    at N = 5): the exact Poisson interval covers each true mean dwell in at least 90 % of
    the draws (95 % nominal, less the missed short dwells' bias, module docstring)."""
    rng = np.random.default_rng(5)
    taus = {3: 1000.0, 4: 800.0}
    covered = {3: 0, 4: 0}
    for _ in range(200):
        stats = occ.point_statistics(_point(rng, taus, 4, 5000), 5, draws=10)
        for n, tau in taus.items():
            covered[n] += stats.residence_low[n] <= tau <= stats.residence_high[n]
    assert covered[3] >= 180 and covered[4] >= 180


def test_censoring_biases_the_naive_mean_but_not_the_estimate():
    """Dwells of mean 3000 periods in runs of 2000: most dwells are cut by the run's ends,
    so their plain mean is far below 3000; time over exits, pooled over 200 draws, is not."""
    rng = np.random.default_rng(6)
    taus = {2: 3000.0, 3: 3000.0}
    naive, exposure, exits = [], 0.0, 0
    for _ in range(200):
        runs = _point(rng, taus, 4, 2000)
        for r in runs:
            naive += [p for lv, p in zip(r.spans.level, r.spans.periods) if lv >= 0]
        stats = occ.point_statistics(runs, 5, draws=10)
        exposure += stats.exposure_periods[[2, 3]].sum()
        exits += int(stats.exits[[2, 3]].sum())
    assert np.mean(naive) < 0.5 * 3000.0
    assert exposure / exits == pytest.approx(3000.0, rel=0.1)


def test_the_occupation_interval_covers_the_true_occupation_in_most_draws():
    """Occupation 2/3 : 1/3 (dwells 600 and 300 periods, starts from the stationary law),
    4 runs of 20,000 periods: the block bootstrap's 95 % interval covers 2/3 in at least
    85 % of 200 draws, and the intervals are not so wide that they cover trivially: their
    median width stays within 1.5 times 2 x 1.96 sd of the time fraction of an alternating
    exponential process, sd^2 = 2 t_a^2 t_b^2 / ((t_a + t_b)^3 T), T = 80,000 periods."""
    rng = np.random.default_rng(7)
    taus = {3: 600.0, 4: 300.0}
    covered, widths = 0, []
    for _ in range(200):
        stats = occ.point_statistics(_point(rng, taus, 4, 20_000), 5, draws=200, seed=int(rng.integers(1 << 30)))
        covered += stats.occupation_low[3] <= 2 / 3 <= stats.occupation_high[3]
        widths.append(stats.occupation_high[3] - stats.occupation_low[3])
    assert covered >= 170
    sd = math.sqrt(2 * 600.0**2 * 300.0**2 / (900.0**3 * 80_000))
    assert np.median(widths) < 1.5 * 2 * 1.96 * sd


def test_the_bootstrap_draws_every_part_of_a_run_alike():
    """A level seen only in the last tenth of one run (3 for 18,000 periods, then 4 and
    3 alternating every 200): its bootstrap replicates centre on its estimate and the
    interval holds the estimate. A moving block that must fit inside the run (the
    bootstrap before the circular one) draws the run's end far less often than its
    middle: its replicates averaged 0.019 for an estimate of 0.05 (interval [0, 0.079];
    circular: 0.049, [0, 0.136])."""
    rng = np.random.default_rng(12)
    truth = np.r_[np.full(18_000, 3), np.tile(np.r_[np.full(200, 4), np.full(200, 3)], 5)]
    stats = occ.point_statistics([run_states(*records(rng, truth))], 5, draws=2000, seed=3)
    estimate = stats.occupation[4]
    assert estimate == pytest.approx(0.05, abs=0.002)
    assert stats.occupation_low[4] <= estimate <= stats.occupation_high[4]
    assert stats.occupation_draws[:, 4].mean() == pytest.approx(estimate, rel=0.05)


def test_no_switch_gives_the_lifetime_lower_bound():
    rng = np.random.default_rng(8)
    runs = [run_states(*records(rng, np.full(9800, 3))) for _ in range(3)]
    stats = occ.point_statistics(runs, 5, draws=50)
    assert stats.no_switch and stats.switches == 0 and stats.switch_rate_per_1000 == 0.0
    assert stats.occupation[3] == 1.0
    assert stats.residence_lower_bound[3] == pytest.approx(3 * 9800 / math.log(20.0))
    assert stats.occupation_low[3] == stats.occupation_high[3] == 1.0


def test_transitions_and_switch_rate_count_each_jump():
    rng = np.random.default_rng(9)
    truth = np.r_[np.full(1000, 2), np.full(1000, 3), np.full(1000, 4), np.full(1000, 3)]
    stats = occ.point_statistics([run_states(*records(rng, truth))], 5, draws=20)
    assert stats.switches == 3
    assert stats.transitions[2, 3] == 1 and stats.transitions[3, 4] == 1 and stats.transitions[4, 3] == 1
    assert stats.switch_rate_per_1000 == pytest.approx(3000 / 4000)
    np.testing.assert_allclose(stats.occupation[2:5], [0.25, 0.5, 0.25], atol=0.01)


def test_snapshot_fractions_count_the_runs_at_each_period():
    rng = np.random.default_rng(10)
    runs = [run_states(*records(rng, np.r_[np.full(1500, 3), np.full(2600, 4)])),
            run_states(*records(rng, np.full(4100, 3)))]
    got = occ.snapshot_fractions(runs, 5, (500, 1000, 2000, 4000))
    np.testing.assert_allclose(got[:, 3], [1.0, 1.0, 0.5, 0.5])
    np.testing.assert_allclose(got[:, 4], [0.0, 0.0, 0.5, 0.5])


def test_snapshots_count_only_the_runs_resolved_there_with_their_interval():
    """At period 1000 the first run is between two plateaus: the fraction and its Wilson
    interval are over the two runs resolved there, not over all three."""
    from granpipe import cli
    from granpipe.analysis.states import wilson_interval

    rng = np.random.default_rng(11)
    first = records(rng, np.full(4100, 3))
    first[0][900:1100] += 0.5
    runs = [run_states(*first), run_states(*records(rng, np.full(4100, 4))),
            run_states(*records(rng, np.full(4100, 4)))]
    np.testing.assert_array_equal(occ.snapshot_resolved_runs(runs, (500, 1000)), [3, 2])
    ds = occ.occupation_dataset({(20.0, 0.5, 5, 50.0): runs}, draws=20, snapshot_periods=(500, 1000))
    np.testing.assert_array_equal(ds["snapshot_runs"].squeeze().values, [3, 2])
    at500, at1000 = cli._snapshot_rows(ds)[0]["snapshots"]
    assert at500["runs"] == 3 and at500["levels"][3]["fraction"] == pytest.approx(1 / 3)
    assert (at500["levels"][3]["low"], at500["levels"][3]["high"]) == pytest.approx(wilson_interval(1, 3))
    assert at1000["runs"] == 2 and at1000["levels"][4]["fraction"] == 1.0
    assert (at1000["levels"][4]["low"], at1000["levels"][4]["high"]) == pytest.approx(wilson_interval(2, 2))
    occupation = ds["occupation"].squeeze().values[:6]
    expected = 0.5 * np.abs(np.eye(6)[4] - occupation / occupation.sum()).sum()
    assert at1000["distance"] == pytest.approx(expected)


def test_onset_is_where_a_level_first_outweighs_the_one_below():
    gamma = np.array([15.0, 16.0, 17.0, 18.0])
    occupation = np.array([[0.9, 0.1, 0.0], [0.6, 0.4, 0.0], [0.2, 0.8, 0.0], [0.0, 0.3, 0.7]])
    onset, low, high = occ.onset_gamma(gamma, occupation)
    assert math.isnan(onset[0])
    assert onset[1] == pytest.approx(16.0 + 0.2 / 0.8)     # 0.4 - 0.6 = -0.2 -> 0.8 - 0.2 = 0.6
    assert onset[2] == pytest.approx(17.0 + 0.8 / 1.2)     # -0.8 -> 0.4
    assert occ.first_crossing(gamma, [0.1, 0.2, 0.3, 0.4]) == -math.inf    # below the grid
    assert math.isnan(occ.first_crossing(gamma, [-0.1, 0.0, -0.3, -0.4]))  # never
    draws = np.stack([occupation + 0.05 * (k - 2) * np.array([1.0, -1.0, 0.0]) for k in range(5)])
    onset, low, high = occ.onset_gamma(gamma, occupation, draws)
    assert low[1] < onset[1] < high[1]


def test_loop_widths_from_the_branches():
    gamma = np.arange(15.0, 23.0)
    n_up = np.array([0, 0, 2, 2, 3, 3, 4, 4], float)
    n_down = np.array([0, 2, 3, 3, 4, 4, 4, 4], float)
    widths, area = occ.loop_widths(gamma, n_up, n_down, 5)
    # level 2: up at 17, down keeps it to 16; level 3: up 19, down 17; level 4: up 21, down 19
    np.testing.assert_allclose(widths[1:5], [1.0, 1.0, 2.0, 2.0])
    assert math.isnan(widths[5])
    assert area == pytest.approx(np.trapezoid(n_down - n_up, gamma))


def test_bad_options_are_refused_by_name():
    rec = records(np.random.default_rng(0), np.full(100, 2))
    with pytest.raises(ValueError, match="block_periods = 0"):
        occ.block_levels(*rec, 5, block_periods=0)
    with pytest.raises(ValueError, match="tolerance"):
        occ.block_levels(*rec, 5, tolerance=0.7)
    with pytest.raises(ValueError, match="at least one run"):
        occ.point_statistics([], 5)
    mixed = {(21.0, 0.5, 5, 50.0): [run_states(*rec)], (22.0, 0.5, 5, 50.0): [run_states(*rec, block_periods=50)]}
    with pytest.raises(ValueError, match="block_periods, skip_periods, tolerance"):
        occ.occupation_dataset(mixed, draws=10)


def synthetic_occupation(ns=(3, 5), gammas=(17.0, 19.0, 21.0, 25.0), runs=3, periods=6000, seed=11):
    """An occupation Dataset from synthetic hopping runs whose mean level rises with Gamma."""
    rng = np.random.default_rng(seed)
    points = {}
    for n_grains in ns:
        for g in gammas:
            low = min(n_grains - 1, 1 + int((g - 17.0) / 3.0))
            taus = {low: 900.0 - 20 * g, low + 1: 60.0 * (g - 14.0)}
            points[(g, 0.5, n_grains, 50.0)] = [
                run_states(*records(rng, hopping_levels(rng, periods, taus)), n_grains=n_grains)
                for _ in range(runs)]
    return occ.occupation_dataset(points, draws=100, attrs={"continuation_dwell_periods": 300})


def test_the_dataset_has_every_variable_with_cf_attributes(tmp_path):
    from granpipe.datasets import open_dataset, write_netcdf

    ds = synthetic_occupation()
    assert ds["occupation"].dims == ("Gamma", "phi", "N", "f", "level")
    assert ds["level"].values.tolist() == list(range(6))
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert var.attrs.get("units") and var.attrs.get("long_name"), name
    at3 = ds.sel(N=3, phi=0.5, f=50.0)
    assert np.isnan(at3["occupation"].sel(level=[4, 5])).all()          # levels above N
    total = at3["occupation"].sum("level") + at3["unresolved_time_fraction"]
    np.testing.assert_allclose(total, 1.0)
    assert (at3["switches"] > 0).all() and (at3["runs"] == 3).all()
    onset = ds["onset_Gamma"].sel(N=5, phi=0.5, f=50.0)
    assert np.isfinite(onset.sel(level=2))
    assert ds.attrs["block_periods"] == 25 and ds.attrs["skip_periods"] == 0
    path = tmp_path / "occupation.nc"
    write_netcdf(ds, path)
    back = open_dataset(path)
    np.testing.assert_allclose(back["residence_time"].values, ds["residence_time"].values)


@pytest.fixture(scope="module")
def switching_run():
    """N = 5, phi = 0.5, f = 50 Hz, Gamma = 21 from the paper's start, 2000 periods: it holds
    n = 3 and goes to n = 4 between periods 600 and 800 (a run of 10,000 periods from the
    same start hops 3 -> 4 -> 3 -> 4 -> 3; issue 22)."""
    from granpipe.scene import Scene
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    base = Scene.from_dict({"grains": {"N": 5}, "drive": {"Gamma": 21.0}, "observables": {"episodes": False},
                            "integration": {"periods": 2000, "transient_periods": 0}})
    return simulate(replica_scene(base, 20261216, 0), progress=False)


def test_a_simulated_run_switches_from_three_to_four(switching_run):
    states = occ.detect_states(switching_run)
    s = states.spans
    steady = [(int(lv), int(a), int(b)) for lv, a, b in zip(s.level, s.start, s.end) if lv >= 0]
    assert [lv for lv, *_ in steady[:2]] == [3, 4]
    assert 400 <= steady[1][1] <= 1000
    assert steady[0][0] == 3 and s.exit_seen[s.level >= 0][0]
    stats = occ.point_statistics([states], 5, draws=50)
    assert stats.switches >= 1 and stats.transitions[3, 4] >= 1
    assert stats.occupation[3] + stats.occupation[4] > 0.95


def test_snapshot_distance_and_the_noise_floor():
    occupation = np.array([0.0, 0.0, 0.6, 0.4])
    snap = np.array([[0.0, 0.0, 0.6, 0.4], [0.0, 0.0, 0.0, 1.0], [np.nan] * 4])
    d = occ.snapshot_distance(snap, occupation * 0.9)     # renormalised: the unresolved tenth aside
    np.testing.assert_allclose(d[:2], [0.0, 0.6], atol=1e-12)
    assert math.isnan(d[2])
    # against the exact binomial mean |p_hat - p| for two levels, K = 50
    k, p = 50, 0.6
    j = np.arange(k + 1)
    exact = float(np.sum(scipy.stats.binom.pmf(j, k, p) * np.abs(j / k - p)))   # TV = |p_hat - p| for two levels
    assert occ.snapshot_noise(k, np.array([p, 1 - p])) == pytest.approx(exact, rel=0.05)
    # a point where no block was read has no noise floor, and says so without a warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert math.isnan(occ.snapshot_noise(k, np.zeros(4)))


def test_hysteresis_widths_against_the_dwell():
    import xarray as xr

    gamma = np.arange(15.0, 23.0)
    def branches(up, down):
        values = np.array([up, down], float)[:, :, None, None, None]
        return xr.Dataset({"branch_n_resonant": (("direction", "Gamma", "phi", "N", "f"), values)},
                          coords={"direction": ["up", "down"], "Gamma": gamma, "phi": [0.5], "N": [5], "f": [50.0]})
    wide = branches([0, 0, 2, 2, 3, 3, 4, 4], [0, 2, 3, 3, 4, 4, 4, 4])
    closed = branches([0, 0, 2, 2, 3, 3, 4, 4], [0, 0, 2, 2, 3, 3, 4, 4])
    ds = occ.hysteresis_widths({300: wide, 3000: closed})
    assert ds["loop_width"].dims == ("continuation_dwell", "phi", "N", "f", "level")
    np.testing.assert_allclose(ds["loop_width"].sel(continuation_dwell=300).values.ravel()[1:5], [1, 1, 2, 2])
    np.testing.assert_allclose(ds["loop_width"].sel(continuation_dwell=3000).values.ravel()[2:5], [0, 0, 0])
    assert ds["loop_area"].sel(continuation_dwell=3000).item() == 0.0
    assert ds["loop_width"].attrs["units"] == "1" and ds["loop_area"].attrs["long_name"]


def test_a_run_read_back_from_disk_and_a_replica_stack_give_the_same_states(switching_run, tmp_path):
    import xarray as xr

    from granpipe.datasets import open_dataset, write_netcdf

    expected = occ.detect_states(switching_run)
    path = tmp_path / "run.nc"
    write_netcdf(switching_run, path)
    back = occ.detect_states(open_dataset(path))
    np.testing.assert_array_equal(back.blocks.level, expected.blocks.level)
    names = ["kinetic_energy", "elastic_energy", "impact_count", "largest_impact_phase"]
    stack = xr.concat([switching_run[names], switching_run[names]], dim="replica")
    stack.attrs = switching_run.attrs
    both = occ.states_of_replicas(stack)
    assert len(both) == 2
    for states in both:
        np.testing.assert_array_equal(states.spans.start, expected.spans.start)
    ds = occ.occupation_from_runs([stack])
    assert int(ds["runs"].item()) == 2
    assert int(ds["switches"].item()) == 2 * int(expected.spans.exit_seen.sum())


def test_a_batch_of_impact_records_aggregates_as_one_of_impact_rows(switching_run, tmp_path):
    """The occupation study's batches keep per-period impact records, not impact rows
    (granpipe.batchfile, impacts="records"): occupation.nc is the same, value for value."""
    import xarray as xr

    from granpipe import batchfile
    from granpipe.datasets import write_netcdf

    runs = {f"G21_r{r}": switching_run for r in range(2)}
    index = {name: {"Gamma": 21.0, "replica": r} for r, name in enumerate(runs)}
    found = {}
    for how in batchfile.IMPACT_STORAGE:
        path = write_netcdf(batchfile.pack(runs, index, "t", impacts=how), tmp_path / f"{how}.nc")
        found[how] = occ.occupation_from_references([batchfile.reference(path, name) for name in runs],
                                                    draws=20, block_periods=25, skip_periods=0)
    assert "impact_time" not in batchfile.load_batch(tmp_path / "records.nc").variables
    assert int(found["records"]["switches"].item()) >= 2
    xr.testing.assert_identical(found["records"], found["rows"])


def test_a_run_without_impacts_is_refused_by_name(switching_run):
    with pytest.raises(ValueError, match="observables.impacts"):
        occ.detect_states(switching_run.drop_vars("impact_count"))


@pytest.mark.slow
def test_verlet_at_a_fine_step_switches_as_the_event_integrator_does(switching_run):
    """The hopping is the model's, not the integrator's: fixed-step Verlet at dt = 2e-8 s,
    started from the event run's state at period 400 (n = 3, a period boundary, where the
    drive is at phase 0 as at t = 0), switches between n = 3 and n = 4 within 1500 periods
    (measured: 3 -> 4 at period 675, back at 1025, 4 again at 1300; about 4 min)."""
    from granpipe.scene import Scene
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    base = Scene.from_dict({"grains": {"N": 5}, "drive": {"Gamma": 21.0}, "observables": {"episodes": False},
                            "integration": {"periods": 400, "transient_periods": 0}})
    parent = simulate(replica_scene(base, 20261216, 0), progress=False)
    assert occ.detect_states(parent).level_at(399) == 3
    verlet = base.replace(integration={"integrator": "verlet", "dt_s": 2e-8, "periods": 1500},
                          initial={"positions_m": parent["final_x"].values.tolist(),
                                   "velocities_m_s": parent["final_v"].values.tolist()})
    stats = occ.point_statistics([occ.detect_states(simulate(verlet, progress=False), skip_periods=0)], 5, draws=20)
    assert stats.transitions[3, 4] + stats.transitions[4, 3] >= 1
    assert stats.occupation[3] + stats.occupation[4] > 0.95
