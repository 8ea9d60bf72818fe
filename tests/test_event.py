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


@pytest.mark.slow
def test_statistics_agree_with_the_reference():
    """Gamma = 35 (complete resonance, locked): over 100 periods after 100 of
    transient the impact count per period, the mean phase of the largest impact
    (within its statistical error) and the mean energy agree with the
    fixed-step reference."""
    base = Scene.from_dict({"drive": {"Gamma": 35.0},
                            "integration": {"integrator": "verlet", "periods": 200,
                                            "transient_periods": 100}})
    ref = simulate(base, progress=False)
    ev = simulate(base.replace(integration={"integrator": "event"}), progress=False)
    for ds in (ref, ev):
        ds.attrs["mode"] = np.bincount(ds.impact_count.values[100:].ravel()).argmax()
    assert ref.attrs["mode"] == ev.attrs["mode"]
    # The motion wanders chaotically within the locked state (phase spread ~0.04
    # per period, correlated over periods): compare the means against their
    # standard errors from 10 blocks of 10 periods, at three combined errors.
    def mean_and_error(ds):
        blocks = ds.largest_impact_phase.values[100:].reshape(10, 10, 2).mean(axis=1)
        return blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / np.sqrt(10)
    (phase_ref, err_ref), (phase_ev, err_ev) = mean_and_error(ref), mean_and_error(ev)
    assert (np.abs(phase_ev - phase_ref) < 3 * np.hypot(err_ref, err_ev)).all()
    e_ref = ref.kinetic_energy.values[100:].mean()
    e_ev = ev.kinetic_energy.values[100:].mean()
    assert abs(e_ev / e_ref - 1) < 0.01


def test_accuracy_ladder_smoke():
    from granpipe.accuracy import accuracy_cost

    ds = accuracy_cost(quick=True)
    event = ds.collision_integrator.values == "event"
    assert (ds.collision_overlap_error.values[event] < 1e-4).all()
    assert np.isfinite(ds.steady_energy_error.values).all()
    assert (ds.steady_wall_clock.values > 0).all()
