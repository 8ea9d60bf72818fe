"""The event integrator (issue 3) against closed form, conservation laws and the reference.

Tolerances, and where they come from:

* Single collisions. The numerical contact is integrated with the 4th-order
  Runge-Kutta-Nystrom scheme at h = tau / contact_steps, with steps graded
  towards the singular ends of delta^1.5 and every event located on the
  step's Hermite cubic. The measured errors (duration, restitution, peak
  overlap) fall as about contact_steps^-4: at the default 32 they are at most
  6e-7, at 128 at most 5e-9, at every speed (the Hertz problem is
  scale-free) and wall speed (granpipe.accuracy.collision_ladder measures the
  whole ladder). The issue asks for 1e-6 and 1e-8, which these tests enforce.
  A closed-form pair is exact to rounding (1e-14 asked).
* Energy balance. Per period, E[p+1] - E[p] = W_left + W_right - Q; Q is exact
  (the dissipation of a separation step is (1 - eta) times the drop of the
  elastic energy), the wall work is an O(h^4) quadrature and RKN4 conserves
  energy to O(h^4) per contact: both ~ (1 / contact_steps)^4 ~ 1e-6 of the
  energy through the contact. Measured: up to 4e-6 of the largest wall work;
  2e-5 is asserted, while a missing term is a per-cent error.
"""

from __future__ import annotations

import numpy as np
import pytest

from granpipe.collide import collide
from granpipe.scene import Scene
from granpipe.simulate import SimulationError, simulate

SPEEDS = (0.3, 1.0, 3.0)
# (partner, wall speed [m/s], closed_form_pairs): wall contacts are always integrated
CASES = [("wall", 0.0, True), ("wall", 0.5, True), ("grain", 0.0, True), ("grain", 0.0, False)]


def _errors(report):
    return {"duration": report.duration_s.relative_error,
            "restitution": report.velocity_restitution.relative_error,
            "overlap": report.peak_overlap_m.relative_error}


@pytest.mark.parametrize("partner, wall_speed, closed_form", CASES)
@pytest.mark.parametrize("speed", SPEEDS)
def test_collisions_match_closed_form(partner, wall_speed, speed, closed_form):
    default = collide(partner, speed, wall_speed,
                      integration={"integrator": "event", "closed_form_pairs": closed_form})
    tight = collide(partner, speed, wall_speed,
                    integration={"integrator": "event", "closed_form_pairs": closed_form,
                                 "contact_steps": 128})
    exact = partner == "grain" and closed_form
    for name, err in _errors(default).items():
        assert err < (1e-14 if exact else 1e-6), (name, err)
    assert default.kinetic_energy_ratio.relative_error < 2e-6
    for name, err in _errors(tight).items():
        assert err < (1e-14 if exact else 1e-8), (name, err)


def _balance_residual(ds):
    energy = ds.energy_start.values
    work = ds.wall_work.values.sum(axis=1)
    residual = energy[1:] - energy[:-1] - (work[:-1] - ds.dissipated_energy.values[:-1])
    return np.abs(residual).max() / np.abs(ds.wall_work.values).max()


@pytest.mark.parametrize("gamma", [15.0, 20.0, 35.0])
def test_energy_balance_closes(gamma):
    scene = Scene.from_dict({"drive": {"Gamma": gamma},
                             "integration": {"integrator": "event", "periods": 40}})
    ds = simulate(scene, progress=False)
    assert np.isfinite(ds.energy_start.values).all()
    assert _balance_residual(ds) < 2e-5


def test_order_finite_and_samples_on_schedule():
    scene = Scene.from_dict({
        "drive": {"Gamma": 35.0},
        "integration": {"integrator": "event", "periods": 30},
        "observables": {"trajectory_windows": [[20, 30]], "trajectory_interval_s": 5e-5}})
    ds = simulate(scene, progress=False)
    x = ds.x.values
    assert np.isfinite(x).all() and np.isfinite(ds.v.values).all()
    d = scene.grains.diameter_m
    # grains keep their order, and overlaps stay far below a diameter
    assert (np.diff(x, axis=1) > d * (1 - 0.05)).all()
    # free flight is analytic, so every sample lies exactly on its scheduled time
    expected = 20 / 50.0 + 5e-5 * np.arange(len(ds.time))
    np.testing.assert_allclose(ds.time.values, expected, rtol=0, atol=1e-12)


def test_overlap_guard_stops_the_run():
    scene = Scene.from_dict({"integration": {"integrator": "event", "periods": 5,
                                             "max_overlap_fraction": 1e-5}})
    with pytest.raises(SimulationError, match="max_overlap_fraction"):
        simulate(scene, progress=False)


@pytest.mark.parametrize("reach, touches", [(1.0 + 1e-6, True), (1.0 - 1e-6, False)])
def test_grazing_wall_contact_is_never_missed(reach, touches):
    """A grain at rest at distance g from the left wall, which swings by A = reach g
    towards it: the wall touches the grain at the crest of its swing, tangentially,
    exactly when reach > 1; a root search by sign changes at step ends would miss it."""
    gap = 1e-4
    scene = Scene.from_dict({
        "grains": {"N": 1},
        "tube": {"length_m": 0.05},
        "drive": {"amplitude_m": reach * gap, "frequency_Hz": 50.0},
        "effects": {"dissipation": False},
        "initial": {"positions_m": [2.5e-3 + gap]},
        "integration": {"integrator": "event", "periods": 1, "duration_s": 0.01},
    })
    ds = simulate(scene, progress=False)
    assert (len(ds.episode) > 0) == touches


def test_first_periods_converge_and_follow_the_reference():
    """From the paper's touching start the motion is regular for a while. The event
    trajectory is converged (default and tight settings agree to 5 um over two
    periods) and stays within 20 um of the reference, which drifts from it by
    about 1 um per period: in the jammed start the reference locates each
    compression/separation switch only to its step, the event integrator exactly."""
    base = Scene.from_dict({"integration": {"integrator": "verlet", "periods": 2}, "observables": {
        "trajectory_windows": [[0, 2]], "trajectory_interval_s": 1e-4}})
    ref = simulate(base, progress=False)
    ev = simulate(base.replace(integration={"integrator": "event"}), progress=False)
    tight = simulate(base.replace(integration={"integrator": "event", "contact_steps": 128}),
                     progress=False)
    np.testing.assert_array_equal(ev.time.values, tight.time.values)
    assert np.abs(ev.x.values - tight.x.values).max() < 5e-6
    n = min(len(ref.time), len(ev.time))
    np.testing.assert_allclose(ev.time.values[:n], ref.time.values[:n], atol=2e-8)
    assert np.abs(ev.x.values[:n] - ref.x.values[:n]).max() < 2e-5


def _window_statistics_agree(ref, ev, start: int, periods: int = 100) -> None:
    """Over ``periods`` periods from ``start`` (a locked state) the impact count per
    period, the mean phase of the largest impact (within its statistical error)
    and the mean energy agree with the fixed-step reference."""
    window = slice(start, start + periods)
    modes = [np.bincount(ds.impact_count.values[window].ravel()).argmax() for ds in (ref, ev)]
    assert modes[0] == modes[1]
    # The motion wanders chaotically within the locked state (phase spread ~0.04
    # per period, correlated over periods): compare the means against their
    # standard errors from 10 blocks of 10 periods, at three combined errors.
    def mean_and_error(ds):
        blocks = ds.largest_impact_phase.values[window].reshape(10, periods // 10, 2).mean(axis=1)
        return blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / np.sqrt(10)
    (phase_ref, err_ref), (phase_ev, err_ev) = mean_and_error(ref), mean_and_error(ev)
    assert (np.abs(phase_ev - phase_ref) < 3 * np.hypot(err_ref, err_ev)).all()
    e_ref = ref.kinetic_energy.values[window].mean()
    e_ev = ev.kinetic_energy.values[window].mean()
    assert abs(e_ev / e_ref - 1) < 0.01


def _count_histogram(ds, start: int, end: int, wall: int, bins: int = 10) -> np.ndarray:
    """Share of the periods [start, end) with 0, 1, ... impacts at a wall."""
    return np.bincount(ds.impact_count.values[start:end, wall], minlength=bins)[:bins] / (end - start)


def _locked_states(summary, min_periods: int = 50) -> dict[int, tuple[int, int, float, np.ndarray]]:
    """{n: (start, end, E_t [J], mean phase per wall)} of the longest locked state of each n >= 1."""
    states = {}
    for k in range(summary.sizes["state"]):
        n = int(summary.state_n_resonant.values[k])
        start, end = int(summary.state_start.values[k]), int(summary.state_end.values[k])
        if n >= 1 and end - start >= min_periods and (n not in states or end - start > states[n][1] - states[n][0]):
            states[n] = (start, end, float(summary.state_E_t.values[k]),
                         summary.state_mean_impact_phase.values[k])
    return states


@pytest.mark.slow
@pytest.mark.parametrize("gamma, locked", [(15.0, False), (20.0, True), (35.0, True)])
def test_vibrated_run_statistics_agree_with_the_reference(gamma, locked):
    """The issue's comparison: N = 5, phi = 0.5, f = 50 Hz, 1000 periods (500
    of transient), event at its default against Verlet at dt = 1e-8 s. The runs
    are chaotic and switch states (at Gamma = 20 the reference visits n = 4, 0,
    3, 0, 3; event n = 3, 0, 3), so states are compared, not trajectories:

    * every locked state (n >= 1, >= 50 periods) that both runs visit: mean
      energy within 1% (the issue's bound; measured <= 0.1%), mean phase of the
      largest impact within 0.01 period (a locked phase spreads by ~0.03 a
      period, so 50 periods leave a standard error <= 0.005), and the impact
      count histogram within a total-variation distance of 0.15;
    * a disordered run (Gamma = 15): the impact count histograms over periods
      500-1000 within a total-variation distance of 0.15 (two samples of 500
      correlated periods over ~5 counts differ by ~0.05-0.1 from sampling
      alone), and the same mode;
    * at Gamma = 35 also the statistics of periods 500-600 (_window_statistics_agree;
      measured: energy within 0.67 %, phases within 0.21 of three standard errors).
    """
    from granpipe.analysis import summarize_run

    base = Scene.from_dict({"drive": {"Gamma": gamma}, "observables": {"episodes": False},
                            "integration": {"integrator": "verlet", "dt_s": 1.0e-8, "periods": 1000,
                                            "transient_periods": 500}})
    runs = {"verlet": simulate(base, progress=False),
            "event": simulate(base.replace(integration={"integrator": "event"}), progress=False)}
    if gamma == 35.0:   # complete resonance, locked: the first 100 recorded periods, as statistics
        _window_statistics_agree(runs["verlet"], runs["event"], 500)
    summaries = {k: summarize_run(ds, window=(500, 1000), energy_window=(900, 1000)) for k, ds in runs.items()}
    if not locked:
        assert summaries["verlet"].mode.item() == summaries["event"].mode.item() == "NRM"
        for wall in (0, 1):
            tv = 0.5 * np.abs(_count_histogram(runs["verlet"], 500, 1000, wall)
                              - _count_histogram(runs["event"], 500, 1000, wall)).sum()
            assert tv < 0.15, f"wall {wall}: impact count histograms differ by {tv:.3f}"
        return
    states = {k: _locked_states(s) for k, s in summaries.items()}
    common = sorted(set(states["verlet"]) & set(states["event"]))
    assert common, f"no locked state in both runs: {states}"
    for n in common:
        (r0, r1, e_ref, ph_ref), (e0, e1, e_ev, ph_ev) = states["verlet"][n], states["event"][n]
        assert abs(e_ev / e_ref - 1.0) < 0.01, f"n = {n}: energy {e_ev:.6e} J against {e_ref:.6e} J"
        dphase = (ph_ev - ph_ref + 0.5) % 1.0 - 0.5
        assert (np.abs(dphase) < 0.01).all(), f"n = {n}: mean phases {ph_ev} against {ph_ref}"
        for wall in (0, 1):
            tv = 0.5 * np.abs(_count_histogram(runs["verlet"], r0, r1, wall)
                              - _count_histogram(runs["event"], e0, e1, wall)).sum()
            assert tv < 0.15, f"n = {n}, wall {wall}: impact count histograms differ by {tv:.3f}"

def test_accuracy_ladder_smoke():
    from pathlib import Path

    import yaml

    from granpipe.accuracy import accuracy_cost

    smoke = Path(__file__).resolve().parents[1] / "config" / "smoke.yaml"
    ds = accuracy_cost(**yaml.safe_load(smoke.read_text())["accuracy"])  # the CI smoke ladder
    event = ds.collision_integrator.values == "event"
    assert (ds.collision_overlap_error.values[event] < 1e-4).all()
    distance = ds.steady_fraction_distance.values
    assert ((distance >= 0) & (distance <= 1)).all()
    assert (ds.steady_replicas.values >= 1).all() and (ds.steady_wall_clock.values > 0).all()
