"""Watching a run never changes it (issue 21, item 1).

* For both integrators, a run that records a trajectory (windows in the
  transient and at the run's end, several intervals), with episodes and
  impacts on or off, is bit for bit the same scene recorded without a
  trajectory: per-period energies, impacts, episodes and the final state
  (np.array_equal, never allclose). The scenes include chaotic ones (N = 5 at
  Gamma 15 and 20, N = 10 at 25 Hz), where any perturbation of the rounding
  grows to a different state within 100-300 periods. On main (3a24131) every
  case here fails: the event integrator ended its flights, steps and
  closed-form pairs at the samples, so its runs differed from the window on
  (energies, impacts, final positions); the reference integrator's dynamics
  were already the same, but its final state kept the trajectory's window
  counter, which now ends at 0 as in a run without windows.
* A continued run with a trajectory is the continued run without.
* Recording nothing at all (no energy either) leaves the final state as well.
* The samples are accurate: a closed-form pair's interior follows the Hertz
  law (against the incomplete beta function), and the interpolated samples of
  an integrated collision agree with the closed form, positions, velocities
  and the wall force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granpipe import physics
from granpipe.scene import Scene
from granpipe.simulate import simulate

N5 = {"grains": {"N": 5}, "tube": {"phi": 0.5}, "drive": {"frequency_Hz": 50.0}}
N10 = {"grains": {"N": 10}, "tube": {"phi": 0.5}, "drive": {"frequency_Hz": 25.0, "Gamma": 25.0}}
VERLET = {"grains": {"N": 2}, "drive": {"Gamma": 20.0}, "integration": {"integrator": "verlet", "dt_s": 5e-7}}

CASES = {
    # id: (scene, periods, observables of the watched run)
    "N5 Gamma 15, window in the transient": (
        {**N5, "drive": {**N5["drive"], "Gamma": 15.0}}, 300,
        {"trajectory_windows": [[50, 52]], "trajectory_interval_s": 1e-4}),
    "N5 Gamma 20, window at the end, fine interval": (
        {**N5, "drive": {**N5["drive"], "Gamma": 20.0}}, 300,
        {"trajectory_windows": [[298, 300]], "trajectory_interval_s": 1e-6}),
    "N5 Gamma 20, two windows, no episodes or impacts": (
        {**N5, "drive": {**N5["drive"], "Gamma": 20.0}}, 300,
        {"trajectory_windows": [[20, 21], [150, 150.5]], "trajectory_interval_s": 3.3e-5,
         "episodes": False, "impacts": False}),
    "N5 Gamma 20, windows from the start, impacts only": (
        {**N5, "drive": {**N5["drive"], "Gamma": 20.0}, "integration": {"transient_periods": 10}}, 200,
        {"trajectory_windows": [[0, 15]], "trajectory_interval_s": 2e-4, "episodes": False}),
    "N10 25 Hz Gamma 25, coarse interval": (
        N10, 200, {"trajectory_windows": [[30, 32], [199, 200]], "trajectory_interval_s": 7e-4}),
    "verlet N2, windows in the transient and at the end": (
        VERLET, 30, {"trajectory_windows": [[3, 4], [29, 30]], "trajectory_interval_s": 1e-5}),
    "verlet N2, no episodes or impacts": (
        VERLET, 30, {"trajectory_windows": [[10, 10.5]], "trajectory_interval_s": 3e-6,
                     "episodes": False, "impacts": False}),
}

ENERGY = ("energy_start", "kinetic_energy", "elastic_energy", "wall_work", "dissipated_energy")
IMPACTS = ("impact_wall", "impact_time", "impact_force", "impact_count", "largest_impact_phase",
           "largest_impact_force")
EPISODES = ("episode_contact", "episode_start", "episode_end", "episode_peak_force", "episode_peak_time",
            "episode_entry_speed", "episode_exit_speed", "episode_max_overlap")


def _scene(base: dict, periods: int, observables: dict) -> Scene:
    integration = {"integrator": "event", **base.get("integration", {}), "periods": periods}
    return Scene.from_dict({**base, "integration": integration, "observables": observables})


RECORDER_STATE = {
    "episodes": ("contact_start", "contact_peak_force", "contact_peak_time", "contact_max_overlap",
                 "contact_entry_speed"),
    "impacts": ("detector_tracking", "detector_candidate_force", "detector_candidate_time",
                "detector_valley_force"),
    "energy": ("kinetic_energy", "elastic_energy", "left_wall_power", "right_wall_power", "dissipation_rate"),
}
"""The final state's parts that a recorder keeps for itself (the episode so far, the
peak detectors, the reference integrator's trapezoids): they exist only where it
records. contact_entry_speed is the episode's too where it is open: the reference
integrator sets it for episodes only, the event integrator's closed-form pairs for
episodes only (an integrated contact's steps read the value its own start set). The
trajectory's schedule (next_sample_time, trajectory_window) ends as in a run without."""


def _final(ds, observables: dict | None = None) -> list[str]:
    """The final-state variables two runs must share: all, less the parts of each
    recorder that ``observables`` turns off."""
    off = [part for name, parts in RECORDER_STATE.items() if not (observables or {}).get(name, True)
           for part in parts]
    return [name for name in ds.data_vars if name.startswith("final_") and name[len("final_"):] not in off]


def assert_same_run(watched, unwatched, names) -> None:
    for name in names:
        assert np.array_equal(watched[name].values, unwatched[name].values, equal_nan=True), (
            f"{name} differs between the watched and the unwatched run")


_unwatched: dict[str, object] = {}


def unwatched_run(case: str):
    """The case's scene with every recorder but the trajectory (computed once)."""
    if case not in _unwatched:
        base, periods, _ = CASES[case]
        _unwatched[case] = simulate(_scene(base, periods, {}), progress=False)
    return _unwatched[case]


@pytest.mark.parametrize("case", list(CASES))
def test_a_trajectory_leaves_the_run_bit_identical(case):
    base, periods, observables = CASES[case]
    watched = simulate(_scene(base, periods, observables), progress=False)
    unwatched = unwatched_run(case)
    interval = observables["trajectory_interval_s"]
    f = watched.attrs["f"]
    transient = base.get("integration", {}).get("transient_periods", 0)
    windows = [(max(a, transient), b) for a, b in observables["trajectory_windows"]]
    expected = sum(math.ceil((b - a) / f / interval - 1e-9) for a, b in windows)
    assert abs(watched.sizes["time"] - expected) <= len(windows)
    names = list(ENERGY) + _final(unwatched, observables)
    assert "final_x" in names and "final_trajectory_window" in names
    if observables.get("impacts", True):
        names += IMPACTS
    if observables.get("episodes", True):
        names += EPISODES
    assert_same_run(watched, unwatched, names)
    assert watched.attrs["kernel_steps"] == unwatched.attrs["kernel_steps"]
    assert watched.attrs["kernel_events"] == unwatched.attrs["kernel_events"]
    # the event integrator samples on the scheduled grid, every interval from each
    # window's start (samples in the transient are passed over); the reference
    # integrator at its first step on or after each grid time
    t = watched.time.values
    dt = base.get("integration", {}).get("dt_s", 0.0)
    assert t[0] - windows[0][0] / f == pytest.approx(0.0, abs=max(dt, 1e-12) + (interval if transient else 0))
    assert np.diff(t[: min(len(t), 50)]) == pytest.approx(interval, rel=1e-9, abs=dt)


@pytest.mark.parametrize("integrator", ["event", "verlet"])
def test_recording_nothing_leaves_the_final_state(integrator):
    case = "N5 Gamma 20, two windows, no episodes or impacts" if integrator == "event" else \
        "verlet N2, no episodes or impacts"
    base, periods, _ = CASES[case]
    nothing = {"energy": False, "impacts": False, "episodes": False}
    silent = simulate(_scene(base, periods, nothing), progress=False)
    assert_same_run(silent, unwatched_run(case), _final(silent, nothing))


def test_a_continued_run_with_a_trajectory_is_the_one_without():
    base = {**N5, "drive": {**N5["drive"], "Gamma": 20.0}}
    parent = simulate(_scene(base, 100, {"trajectory_windows": [[90, 100]], "trajectory_interval_s": 1e-4}),
                      progress=False)
    quiet_parent = simulate(_scene(base, 100, {}), progress=False)
    assert_same_run(parent, quiet_parent, _final(parent))
    watched = simulate(_scene(base, 150, {"trajectory_windows": [[0, 2], [148, 150]],
                                          "trajectory_interval_s": 5e-5}), progress=False, continue_from=parent)
    unwatched = simulate(_scene(base, 150, {}), progress=False, continue_from=quiet_parent)
    assert watched.time.values[0] == pytest.approx(100 / 50.0, abs=1e-15)
    assert_same_run(watched, unwatched, list(ENERGY) + list(IMPACTS) + list(EPISODES) + _final(watched))


# --- the samples are accurate ------------------------------------------------------------------------


def test_pair_interior_follows_the_hertz_law():
    """The normalised compression z(tau) of kernels.pairs against its inverse,
    tau = (2/5) B(z^2.5; 2/5, 1/2), and the rate against energy conservation."""
    from scipy.special import beta, betainc

    from granpipe.kernels.pairs import hertz_compression

    peak = physics.HERTZ_TIME_TO_PEAK
    for tau in np.linspace(0.0, peak, 97):
        z, r = hertz_compression(tau)
        assert 0.0 <= z <= 1.0
        assert 0.4 * beta(0.4, 0.5) * betainc(0.4, 0.5, z ** 2.5) == pytest.approx(tau, abs=1e-13)
        assert r == pytest.approx(math.sqrt(max(1.0 - z ** 2.5, 0.0)), abs=1e-12)
    assert hertz_compression(peak)[0] == pytest.approx(1.0, abs=1e-14)


def exact_collision(scene: Scene, t: np.ndarray, t0: float, u: float, wall: bool):
    """Overlap [m] and overlap rate [m/s] of an isolated Hertz collision starting at
    t0 [s] at approach speed u [m/s] (with eta_sep in separation), at times t."""
    from granpipe.kernels.pairs import hertz_compression

    d = physics.derive(scene)
    k, mu = (d.k_wall, d.mass_kg) if wall else (d.k_grain, 0.5 * d.mass_kg)
    eta = scene.contact.eta_sep
    dmax = physics.peak_overlap_m(k, mu, u)
    t_peak = physics.HERTZ_TIME_TO_PEAK * dmax / u
    delta, rate = np.zeros_like(t), np.zeros_like(t)
    for j, s in enumerate(t - t0):
        if 0.0 <= s <= t_peak:
            z, r = hertz_compression(s * u / dmax)
            delta[j], rate[j] = dmax * z, u * r
        elif t_peak < s <= t_peak * (1 + 1 / math.sqrt(eta)):
            z, r = hertz_compression((t_peak * (1 + 1 / math.sqrt(eta)) - s) * math.sqrt(eta) * u / dmax)
            delta[j], rate[j] = dmax * z, -math.sqrt(eta) * u * r
    return delta, rate, dmax, k


def collision_scene(closed_form: bool, wall: bool) -> Scene:
    """Two grains between walls at rest: grain 0 meets grain 1 at 1 m/s (wall False)
    or the left wall at 1 m/s (wall True) after 1 ms; samples every 0.1 us around it;
    the exact sign switch of eta, as in the closed form."""
    x = [6.0e-3, 12.0e-3] if not wall else [3.5e-3, 12.5e-3]
    v = [0.5, -0.5] if not wall else [-1.0, 0.0]
    return Scene.from_dict({
        "grains": {"N": 2}, "tube": {"phi": 0.5}, "drive": {"Gamma": 0.0}, "contact": {"switch_width_m_s": 0.0},
        "integration": {"integrator": "event", "periods": 1, "closed_form_pairs": closed_form,
                        "contact_steps": 32},
        "initial": {"positions_m": x, "velocities_m_s": v},
        "observables": {"trajectory_windows": [[0.049, 0.055]], "trajectory_interval_s": 1e-7}})


@pytest.mark.parametrize("wall, closed_form, tolerance", [
    (False, True, 1e-12),     # the pair's closed form: exact up to rounding (measured 1e-13)
    (False, False, 1e-5),     # integrated: RKN4 at 32 steps a contact, and the step's cubics
    (True, False, 1e-5),
])
def test_samples_follow_the_collision(wall, closed_form, tolerance):
    """Tolerances are relative to the peak overlap and the approach speed. Measured:
    the integrated samples within 1.1e-6 of both, the wall force within 1.7e-6 of
    its peak."""
    scene = collision_scene(closed_form, wall)
    ds = simulate(scene, progress=False)
    t = ds.time.values
    x = ds.x.values
    vel = ds.v.values
    d = physics.derive(scene)
    t0 = 1.0e-3
    delta, rate, dmax, k = exact_collision(scene, t, t0, 1.0, wall)
    in_contact = delta > 0
    assert in_contact.sum() > 100
    if wall:
        got_delta = ds.wall_position.values[:, 0] + d.radius_m - x[:, 0]
        got_rate = -vel[:, 0]
    else:
        got_delta = scene.grains.diameter_m - (x[:, 1] - x[:, 0])
        got_rate = vel[:, 0] - vel[:, 1]
    assert np.abs(got_delta - np.where(in_contact, delta, got_delta)).max() < tolerance * dmax
    assert np.abs(got_rate - np.where(in_contact, rate, got_rate)).max() < tolerance * 1.0
    # outside the contact the grains fly: their overlap is negative
    assert (got_delta[~in_contact & (t < t0)] < 1e-12).all()
    if wall:
        eta = np.where(rate > 0, 1.0, scene.contact.eta_sep)
        force = eta * k * np.maximum(delta, 0.0) ** 1.5
        assert np.abs(ds.wall_force.values[:, 0] - force).max() < 3 * tolerance * force.max()
