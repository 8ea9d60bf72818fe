"""Gravity (effects.gravity) end to end, for both integrators.

A grain dropped from a height h onto a static wall, gravity along the tube
towards it: between contacts it flies exactly as a projectile, so

* it first touches after sqrt(2 h / g) at sqrt(2 g h);
* each flight lasts 2 u / g at the exit speed u of the contact before, and it
  comes back at u; the apex in between is u^2 / (2 g) above the wall;
* each contact returns the velocity ratio sqrt(eta_sep), up to gravity's
  pull during the contact: it acts for the duration tau, so it changes the
  exit speed by O(g tau / u), and only through the dissipation (in an elastic
  contact the energy at overlap 0 is that at entry), which bounds the change
  by (1 - eta_sep) g tau / u (measured: a third of the bound);
* per period the energy closes with gravity's work, energy_start[p + 1] -
  energy_start[p] = wall_work[p] + gravity_work[p] - dissipated_energy[p].

Tolerances: the event integrator's flight is exact (1e-12 asserted, the
period boundaries splitting a flight leave 2e-13); the reference kernel's is
exact for constant force up to its step, which it locates the contact to
(2 dt, and 2 g dt for the speeds, which are half-step rates); the apex is
read from samples every SAMPLE_S, whose nearest falls g SAMPLE_S^2 / 8
below it at most. The energy
balance: as tests/test_event.py (2e-5 of the largest term asserted; measured
1.5e-6 event, 4e-8 verlet), while leaving out gravity's work opens it by
13-100 % of that scale.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granpipe.scene import Scene
from granpipe.simulate import simulate

G = 9.81
HEIGHT_M = 0.01
RADIUS_M = 2.5e-3
SAMPLE_S = 1e-4
DT_S = 1e-8
INTEGRATORS = ["event", "verlet"]


def _bounce(integrator: str, eta_sep: float = 0.9):
    scene = Scene.from_dict({
        "grains": {"N": 1}, "tube": {"length_m": 0.1}, "drive": {"frequency_Hz": 10.0},
        "contact": {"eta_sep": eta_sep},
        "effects": {"gravity": True, "gravity_m_s2": -G, "wall_motion": False},
        "initial": {"positions_m": [RADIUS_M + HEIGHT_M]},
        "integration": {"integrator": integrator, "dt_s": DT_S, "periods": 3},
        "observables": {"trajectory_windows": [[0, 3]], "trajectory_interval_s": SAMPLE_S}})
    return simulate(scene, progress=False)


def _tolerances(integrator: str) -> tuple[float, float]:
    """(time [s], speed [m/s]) to which the free flight is exact."""
    return (1e-12, 1e-12) if integrator == "event" else (2 * DT_S, 2 * G * DT_S)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_bouncing_grain_flies_as_a_projectile(integrator):
    ds = _bounce(integrator)
    start, end = ds.episode_start.values, ds.episode_end.values
    entry, exit_ = ds.episode_entry_speed.values, ds.episode_exit_speed.values
    assert len(start) == 4 and (ds.episode_contact.values == 0).all()
    dt, dv = _tolerances(integrator)
    assert start[0] == pytest.approx(math.sqrt(2 * HEIGHT_M / G), abs=dt, rel=1e-12)
    assert entry[0] == pytest.approx(math.sqrt(2 * G * HEIGHT_M), abs=dv, rel=1e-12)
    np.testing.assert_allclose(start[1:] - end[:-1], 2 * exit_[:-1] / G, rtol=1e-12, atol=2 * dt)
    np.testing.assert_allclose(entry[1:], exit_[:-1], rtol=1e-12, atol=2 * dv)
    x, t = ds.x.values[:, 0] - RADIUS_M, ds.time.values
    for k in range(len(start) - 1):
        apex = x[(t > end[k]) & (t < start[k + 1])].max()
        expected = exit_[k] ** 2 / (2 * G)
        slack = exit_[k] * dv / G + 1e-12       # from the exit speed's own error
        assert expected - G * SAMPLE_S**2 / 8 - slack <= apex <= expected + slack


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("eta_sep", [0.9, 1.0])
def test_bouncing_grain_restitution(integrator, eta_sep):
    ds = _bounce(integrator, eta_sep)
    entry = ds.episode_entry_speed.values
    ratio = ds.episode_exit_speed.values / entry
    duration = ds.episode_end.values - ds.episode_start.values
    bound = (1 - eta_sep) * G * duration / entry
    # the integrators' own error in one collision (tests/test_event.py, tests/test_validation.py;
    # verlet's speeds are half-step rates, off by g dt / 2 each)
    accuracy = 1e-6 if integrator == "event" else 4 * (DT_S / duration) ** 2 + G * DT_S / entry
    assert (np.abs(ratio / math.sqrt(eta_sep) - 1) <= bound + accuracy).all(), ratio


def _balance(ds, with_gravity: bool = True) -> float:
    """Largest period residual of the energy balance, relative to its largest term."""
    e = ds.energy_start.values
    work = ds.wall_work.values.sum(axis=1) + (ds.gravity_work.values if with_gravity else 0.0)
    residual = e[1:] - e[:-1] - (work[:-1] - ds.dissipated_energy.values[:-1])
    scale = max(np.abs(ds.wall_work.values).max(), np.abs(ds.gravity_work.values).max())
    return float(np.abs(residual).max() / scale)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_energy_balance_of_the_bounce_closes_with_gravity_work(integrator):
    ds = _bounce(integrator)
    assert (ds.wall_work.values == 0.0).all()
    # the fall: gravity's work is m g h to the first contact, and then some
    assert ds.gravity_work.values[0] > 0.0
    assert _balance(ds) < 2e-5
    assert _balance(ds, with_gravity=False) > 0.1


@pytest.mark.parametrize("integrator, periods", [("event", 40), ("verlet", 4)])
@pytest.mark.parametrize("g", [-9.81, -200.0])
def test_energy_balance_of_a_vibrated_chain_closes_with_gravity_work(integrator, periods, g):
    scene = Scene.from_dict({"effects": {"gravity": True, "gravity_m_s2": g},
                             "integration": {"integrator": integrator, "periods": periods}})
    ds = simulate(scene, progress=False)
    assert _balance(ds) < 2e-5
    assert _balance(ds, with_gravity=False) > 0.05


def test_gravity_work_is_absent_without_gravity():
    ds = simulate(Scene.from_dict({"integration": {"periods": 3}}), progress=False)
    assert "gravity_work" not in ds and "energy_start" in ds
