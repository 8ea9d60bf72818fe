"""The reference integrator against closed-form results (SPEC section 2).

Tolerances follow from the step: with tau the contact duration, the
compression/separation switch is located to within one step, which shifts the
duration by at most (1 - eta_sep) dt / tau relative (the late switch pushes
with 1 instead of eta_sep for up to dt) and the returned energy by
O((dt / tau)^2); velocity Verlet's own error is O((dt / tau)^2) on all four.
"""

import math

import numpy as np
import pytest

from granpipe import physics
from granpipe.collide import collide, collision_scene
from granpipe.scene import Scene, SceneError
from granpipe.simulate import SimulationError, simulate

DT = 1.0e-8
REFERENCE = {"integrator": "verlet", "dt_s": DT}
SPEEDS = (0.1, 0.5, 2.0)


def _tolerances(report, eta_sep=0.9):
    ratio = DT / report.duration_s.closed_form
    return {"duration": 2.0 * (1.0 - eta_sep) * ratio + ratio**2, "energy": 4.0 * ratio**2}


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("partner, wall_speed", [("wall", 0.0), ("wall", 0.3), ("grain", 0.0)])
def test_collision_matches_hertz(partner, wall_speed, speed):
    r = collide(partner, speed, wall_speed, integration=REFERENCE)
    tol = _tolerances(r)
    assert r.duration_s.relative_error < tol["duration"]
    assert r.velocity_restitution.relative_error < tol["energy"]
    assert r.kinetic_energy_ratio.relative_error < tol["energy"]
    assert r.peak_overlap_m.relative_error < tol["energy"]


def test_restitution_is_sqrt_eta_not_eta():
    """The paper's 'restitution 0.9' is the energy ratio: the speed ratio is sqrt(0.9)."""
    r = collide("wall", 1.0, integration=REFERENCE)
    assert r.velocity_restitution.measured == pytest.approx(math.sqrt(0.9), rel=1e-7)
    assert r.kinetic_energy_ratio.measured == pytest.approx(0.9, rel=1e-7)


def test_elastic_collision_duration_is_hertz_2_9432():
    r = collide("wall", 1.0, integration=REFERENCE, eta_sep=1.0)
    d = physics.derive(Scene.from_dict({"grains": {"N": 1}}))
    tau = physics.HERTZ_DURATION_COEFF * (4 * d.k_wall / (5 * d.mass_kg)) ** -0.4
    assert r.duration_s.measured == pytest.approx(tau, rel=1e-6)
    assert r.velocity_restitution.measured == pytest.approx(1.0, abs=1e-8)


def _free_scene(positions, velocities, eta_sep=1.0, periods=20, **observables):
    return Scene.from_dict({
        "grains": {"N": len(positions)}, "tube": {"phi": 0.5}, "drive": {"Gamma": 0.0},
        "contact": {"eta_sep": eta_sep}, "effects": {"wall_motion": False},
        "integration": {**REFERENCE, "periods": periods},
        "initial": {"positions_m": positions, "velocities_m_s": velocities},
        "observables": {"impacts": False, **observables}})


def test_elastic_chain_conserves_energy():
    """Many collisions (grain-grain and with both walls) between static walls."""
    scene = _free_scene([0.005, 0.015, 0.026, 0.037, 0.046], [1.0, -0.5, 0.3, -0.8, 0.2])
    ds = simulate(scene)
    energy = ds.energy_start.values
    assert ds.sizes["episode"] > 100
    # Verlet's energy error is bounded (no drift) at ~(dt/tau)^2 = 4e-8 per contact in progress.
    assert np.ptp(energy[1:]) / energy[1] < 1e-7
    assert energy[1] == pytest.approx(0.5 * physics.derive(scene).mass_kg * (1 + .25 + .09 + .64 + .04),
                                      rel=1e-7)
    assert np.all(ds.dissipated_energy.values == 0.0)


def test_newtons_cradle_passes_momentum_through_resting_chain():
    d = 5e-3
    positions = [0.02] + [0.0251 + i * d for i in range(4)]
    scene = _free_scene(positions, [0.5, 0, 0, 0, 0], periods=1,
                        trajectory_windows=[[0.0, 1.0]], trajectory_interval_s=1e-5)
    scene = scene.replace(integration={"duration_s": 4e-3})
    ds = simulate(scene)
    m = physics.derive(scene).mass_kg
    momentum = m * ds.v.sum("grain").values
    assert np.allclose(momentum, m * 0.5, rtol=1e-9)
    v_end = ds.v.isel(time=-1).values
    # A Hertz chain sends a solitary wave: the last grain leaves with nearly all of it.
    assert v_end[-1] > 0.85 * 0.5
    assert abs(v_end[0]) < 0.1 * 0.5
    assert np.all(np.diff(ds.x.values, axis=1) > d * 0.95)


@pytest.fixture(scope="module")
def vibrated_run():
    scene = Scene.from_dict({"integration": {**REFERENCE, "periods": 6},
                             "observables": {"trajectory_windows": [[0, 6]], "trajectory_interval_s": 2e-5}})
    return scene, simulate(scene)


def test_energy_balance_closes_in_vibrated_run(vibrated_run):
    """Injected minus dissipated equals the change of chain energy, per period.

    Trapezoid sums of the powers are O(dt^2) per step, except across the
    switch and the contact ends, where the force jumps; 1e-6 of the energy
    turned over leaves room for those O(dt/tau)^2-weighted steps."""
    _, ds = vibrated_run
    change = np.diff(ds.energy_start.values)
    work = ds.wall_work.sum("wall").values[:-1]
    dissipated = ds.dissipated_energy.values[:-1]
    assert np.all(dissipated > 0)
    turnover = np.abs(work) + dissipated
    assert np.all(np.abs(change - (work - dissipated)) < 1e-6 * turnover)


def test_order_kept_and_finite(vibrated_run):
    scene, ds = vibrated_run
    x = ds.x.values
    d = scene.grains.diameter_m
    limit = scene.integration.max_overlap_fraction * d
    assert np.isfinite(x).all() and np.isfinite(ds.v.values).all()
    assert np.all(np.diff(x, axis=1) > d - limit)
    walls = ds.wall_position.values
    assert np.all(x[:, 0] - d / 2 > walls[:, 0] - limit)
    assert np.all(x[:, -1] + d / 2 < walls[:, 1] + limit)


def test_impacts_recorded_per_period(vibrated_run):
    _, ds = vibrated_run
    counts = ds.impact_count.values
    assert counts.sum() == ds.sizes["impact"]
    assert (counts >= 0).all() and counts[1:].sum() > 0
    phases = ds.impact_phase.values
    assert ((phases >= 0) & (phases < 1)).all()


def test_overlap_guard_stops_run_with_time_and_grains():
    # the limit set after collision_scene, which refuses a collision that passes it
    scene = collision_scene("grain", 2.0, integration=REFERENCE).replace(integration={"max_overlap_fraction": 1e-3})
    with pytest.raises(SimulationError, match=r"t = .* grains 0 and 1 .*max_overlap_fraction = 0.001"):
        simulate(scene)
    with pytest.raises(SceneError, match=r"speed = 2.0: .* must be <= 0.213 m/s"):
        collision_scene("grain", 2.0, integration={**REFERENCE, "max_overlap_fraction": 1e-3})


def test_unrequested_recordings_are_absent():
    scene = Scene.from_dict({"integration": {**REFERENCE, "periods": 1},
                             "observables": {"impacts": False, "episodes": False}})
    ds = simulate(scene)
    assert "episode_start" not in ds and "impact_time" not in ds and "x" not in ds
    assert ds.sizes["period"] == 1 and np.isfinite(ds.kinetic_energy.values).all()
