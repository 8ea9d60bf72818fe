"""Hard cases stay numerically stable (issue 6): each run must keep the
physical invariants, not merely finish.

Invariants checked on every run (:func:`check_invariants`):

* no NaN or inf in any recorded state or energy;
* grain order preserved (x_i < x_{i+1} in every trajectory sample);
* overlaps bounded by the Hertz peak overlap at the scene's fastest-impact
  bound (:func:`granpipe.physics.fastest_impact_speed_m_s`), far below the
  kernel's own fault limit, for every contact episode and every sample;
* grains inside the tube: no grain enters a wall by more than that bound;
* energy balance closed period by period,
  energy_start[p+1] - energy_start[p] == wall_work.sum(wall)[p] - dissipated_energy[p]
  (+ gravity_work[p] with gravity on), within :func:`balance_tolerance_J`.

Tolerance of the energy balance. The residual of a period has two sources:
velocity Verlet's energy is that of a shadow Hamiltonian, which differs from
the true energy by O((omega_c dt)^2) times the energy held in a contact of
angular frequency omega_c ~ pi / tau; and the trapezoid quadrature of the wall
power and dissipation rate, also O((dt / tau)^2). With tau the shortest
expected contact (physics.Derived.shortest_contact_s) both are bounded by
(pi dt / tau_min)^2 times the energy that passed through the period
(|E_p| + |E_p+1| + |W_left| + |W_right| + |Q|). Measured residuals are 10 to
30 times below that bound; a wrong sign or a missing term in any of the
three recorded quantities produces a residual of the order of the term itself,
a few per cent of that scale or more, and fails.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import granpipe
from granpipe import physics
from granpipe.collide import collide
from granpipe.kernels.event import ramp_collision_coefficients
from granpipe.scene import Scene
from granpipe.simulate import run_kernel, simulate

EVENT_EXISTS = (Path(granpipe.__file__).parent / "kernels" / "event.py").exists()
INTEGRATORS = [
    pytest.param("verlet", id="verlet"),
    pytest.param("event", id="event", marks=pytest.mark.skipif(
        not EVENT_EXISTS, reason="src/granpipe/kernels/event.py does not exist yet")),
]

DT_S = 1.0e-7
"""Verlet step of the hard cases: below every case's guard limit (>= 4.5e-7 s)."""

SAMPLE_S = 1.0e-5


def integration_for(integrator: str, **extra) -> dict:
    base = {"integrator": integrator}
    if integrator == "verlet":
        base["dt_s"] = DT_S
    return {**base, **extra}


def quadrature_factor(scene: Scene) -> float:
    """(pi dt / tau_min)^2: the relative energy error of one resolved contact."""
    integ = scene.integration
    if integ.integrator == "verlet":
        return (math.pi * integ.dt_s / physics.derive(scene).shortest_contact_s) ** 2
    return (math.pi / integ.contact_steps) ** 2


def balance_residual_J(ds) -> np.ndarray:
    e = ds.energy_start.values
    w = ds.wall_work.sum("wall").values
    q = ds.dissipated_energy.values
    g = ds.gravity_work.values if "gravity_work" in ds else np.zeros_like(q)   # recorded with gravity on
    return (e[1:] - e[:-1]) - (w[:-1] + g[:-1] - q[:-1])


def balance_tolerance_J(scene: Scene, ds) -> np.ndarray:
    """Per-period bound on the balance residual; see the module docstring.

    The additive 1e-13 J floor is rounding: ~1e6 steps per period, each adding
    a rounding error of 1e-16 relative to energies of at most ~1e-3 J.
    """
    e = ds.energy_start.values
    w = ds.wall_work.values
    q = ds.dissipated_energy.values
    scale = np.abs(e[1:]) + np.abs(e[:-1]) + np.abs(w[:-1]).sum(axis=1) + np.abs(q[:-1])
    return quadrature_factor(scene) * scale + 1.0e-13


def overlap_bounds_m(scene: Scene) -> tuple[float, float]:
    """(grain-grain, grain-wall) peak overlaps at the fastest-impact bound."""
    d = physics.derive(scene)
    v = d.fastest_impact_m_s
    return (physics.peak_overlap_m(d.k_grain, d.mass_kg / 2.0, 2.0 * v),
            physics.peak_overlap_m(d.k_wall, d.mass_kg, v))


def check_invariants(scene: Scene, ds) -> None:
    """Assert every invariant of the module docstring on one run."""
    n = scene.grains.N
    d = physics.derive(scene)
    # where the speed bound is loose (dilute tubes: v_fast ~ 25 m/s) the
    # kernel's own fault limit is the tighter one
    limit = scene.integration.max_overlap_fraction * scene.grains.diameter_m
    gg, gw = (min(b, limit) for b in overlap_bounds_m(scene))
    for name in ("energy_start", "wall_work", "dissipated_energy", "x", "v", "wall_position", "wall_force"):
        if name in ds:
            assert np.isfinite(ds[name].values).all(), f"{name} has non-finite values"
    if "x" in ds:
        x = ds.x.values
        assert len(x) > 0
        if n > 1:
            gaps = np.diff(x, axis=1)
            assert (gaps > 0).all(), "grain order violated"
            assert (scene.grains.diameter_m - gaps).max() <= gg, "grain-grain overlap beyond bound"
        walls = ds.wall_position.values
        assert (walls[:, 0] + d.radius_m - x[:, 0]).max() <= gw, "grain entered the left wall"
        assert (x[:, -1] + d.radius_m - walls[:, 1]).max() <= gw, "grain entered the right wall"
        assert ((x > walls[:, :1]) & (x < walls[:, 1:])).all(), "grain outside the tube"
    if "episode_max_overlap" in ds and ds.sizes.get("episode", 0):
        c = ds.episode_contact.values
        m = ds.episode_max_overlap.values
        wall = (c == 0) | (c == n)
        assert (m[wall] <= gw).all() and (m[~wall] <= gg).all(), "episode overlap beyond bound"
    if "energy_start" in ds and ds.sizes["period"] > 1:
        res = balance_residual_J(ds)
        tol = balance_tolerance_J(scene, ds)
        worst = int(np.argmax(np.abs(res) / tol))
        assert (np.abs(res) <= tol).all(), (
            f"energy balance open in period {worst}: residual {res[worst]:.3e} J > {tol[worst]:.3e} J")


def traced(scene: Scene, periods: float) -> Scene:
    """The scene with trajectories sampled over its first ``periods``."""
    return scene.replace(observables={"trajectory_windows": [[0, periods]],
                                      "trajectory_interval_s": SAMPLE_S})


# name: (scene overrides, periods). Each is short: a few periods at dt = 1e-7 s.
HARD_CASES = {
    "phi=0.95 nearly jammed": ({"tube": {"phi": 0.95}}, 4),
    "phi=0.99 nearly jammed": ({"tube": {"phi": 0.99}}, 4),
    "phi=0.1 dilute": ({"tube": {"phi": 0.1}}, 4),
    "Gamma=0.5 near zero": ({"drive": {"Gamma": 0.5}}, 4),
    "Gamma=100": ({"drive": {"Gamma": 100.0}}, 4),
    "Gamma=200": ({"drive": {"Gamma": 200.0}}, 4),
    "N=1": ({"grains": {"N": 1}}, 6),
    "N=50": ({"grains": {"N": 50}}, 2),
    "f=5 Hz": ({"drive": {"frequency_Hz": 5.0}}, 2),
    "f=200 Hz": ({"drive": {"frequency_Hz": 200.0}}, 10),
}


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("case", list(HARD_CASES))
def test_hard_case_keeps_invariants(case, integrator):
    overrides, periods = HARD_CASES[case]
    scene = Scene().replace(**overrides, integration=integration_for(integrator, periods=periods))
    scene = traced(scene, periods)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    assert ds.sizes["episode"] > 0, "the chain never touched anything: not a hard case"


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("phi", [0.95, 0.99])
def test_jammed_chain_has_persistent_multicontacts(phi, integrator):
    """The nearly jammed cases exercise multi-contacts: a visible fraction of the
    time several contacts are closed at once (measured at Gamma = 20: 2 % of
    the samples at phi = 0.95, 12 % at 0.99; about 0 in free flight). Contacts
    last ~1e-3 T, so even a nearly jammed chain is mostly in flight: the issue's
    "persistent" holds only during the wall pushes."""
    scene = traced(Scene().replace(tube={"phi": phi}, integration=integration_for(integrator, periods=2)), 2)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    x = ds.x.values
    d = scene.grains.diameter_m
    closed = (d - np.diff(x, axis=1)) > 0
    assert (closed.sum(axis=1) >= 2).mean() > 0.01


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_gamma_zero_touching_chain_does_not_drift(integrator):
    """Static walls, the touching state at rest: nothing may move, no energy may appear."""
    scene = traced(Scene().replace(drive={"Gamma": 0.0}, integration=integration_for(integrator, periods=5)), 5)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    x0 = np.array(physics.initial_positions_m(scene))
    # 1e-15 m: the rounding of the initial positions (1e-16 relative to x ~ 1e-2 m)
    # may leave overlaps of that order, whose Hertz forces are ~1e-14 N.
    assert np.abs(ds.x.values - x0).max() < 1.0e-15
    assert np.abs(ds.energy_start.values).max() < 1.0e-20
    assert (ds.wall_work.values == 0.0).all()


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_gamma_near_zero_energy_decays(integrator):
    """A moving chain between nearly still walls (Gamma = 0.01) loses its energy
    to dissipation; the walls can give back at most their tiny work."""
    v0 = [0.4, -0.3, 0.2, -0.1, 0.3]
    scene = Scene().replace(drive={"Gamma": 0.01}, initial={"velocities_m_s": v0},
                            integration=integration_for(integrator, periods=40))
    ds = simulate(traced(scene, 40), progress=False)
    check_invariants(scene, ds)
    e = ds.energy_start.values
    w = ds.wall_work.sum("wall").values
    tol = balance_tolerance_J(scene, ds)
    # never more energy than the walls put in: no numerical heating
    assert (e[1:] - e[:-1] <= np.maximum(w[:-1], 0.0) + tol).all()
    assert e[-1] < 0.5 * e[0], "energy did not decay"
    # each wall collision transfers an impulse of at most 2 m v_max at a wall
    # speed of at most v_0: a bound on the walls' total work
    d = physics.derive(scene)
    wall_hits = int(np.isin(ds.episode_contact.values, [0, scene.grains.N]).sum())
    bound = wall_hits * 2.0 * d.mass_kg * max(abs(v) for v in v0) * d.wall_speed_amplitude_m_s
    assert wall_hits > 0 and np.abs(ds.wall_work.values).sum() <= bound


# --- touching start: the compression/separation switch must not chatter --------

CONVERGENCE_DT_S = (4.0e-8, 2.0e-8, 1.0e-8, 5.0e-9)
CONVERGENCE_WINDOW_S = 2.0e-3  # the first tenth of a period at 50 Hz: all contacts persistent
CONVERGENCE_SAMPLE_S = 1.0e-6


def _touching_start_positions(dt_s: float, eta_sep: float, switch: str = "ramp") -> np.ndarray:
    """Positions of the paper's touching start at common times k * 1 us.

    Samples fall on the first step at or after their nominal time; a first-order
    Taylor step x + v (t_nominal - t_sample) moves each to its nominal time, so
    the comparison does not see the sampling jitter (up to dt * v).
    """
    scene = Scene().replace(
        contact={"eta_sep": eta_sep, "switch": switch},
        integration={"integrator": "verlet", "dt_s": dt_s, "periods": 1,
                     "duration_s": CONVERGENCE_WINDOW_S},
        observables={"trajectory_windows": [[0, 1]], "trajectory_interval_s": CONVERGENCE_SAMPLE_S,
                     "impacts": False})
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    nominal = np.arange(1, int(CONVERGENCE_WINDOW_S / CONVERGENCE_SAMPLE_S) - 2) * CONVERGENCE_SAMPLE_S
    t = ds.time.values
    i = np.minimum(np.searchsorted(t, nominal - 1e-12), len(t) - 1)
    assert np.abs(t[i] - nominal).max() <= dt_s * (1 + 1e-6)
    return ds.x.values[i] + ds.v.values[i] * (nominal - t[i])[:, None]


def _successive_differences(eta_sep: float, switch: str = "ramp") -> list[float]:
    xs = [_touching_start_positions(dt, eta_sep, switch) for dt in CONVERGENCE_DT_S]
    return [float(np.abs(a - b).max()) for a, b in zip(xs, xs[1:])]


def test_touching_start_converges_elastic_control():
    """Control: without the eta switch (eta_sep = 1) the touching start converges
    at velocity Verlet's second order, so any failure of the dissipative test
    below comes from the switch, not from the touching state or the comparison."""
    diffs = _successive_differences(1.0)
    ratios = [a / b for a, b in zip(diffs, diffs[1:])]
    assert all(r > 3.0 for r in ratios), f"differences {diffs}, ratios {ratios} (second order: 4)"


def test_touching_start_converges():
    """The paper's touching initial state, first 2 ms, with the default switch
    (contact.switch = "ramp", w = 1e-3 m/s): the positions at dt, dt/2, dt/4,
    dt/8 must converge at least at first order.

    eta is a continuous function of the half-step overlap rate, which is
    first-order accurate in dt: first order (ratio 2 per halving) is what the
    scheme gives; we demand 1.5 per halving. A rule that chatters, or a
    threshold whose crossing depends on the step, gives ratios near 1.
    Measured: differences 1.03e-7, 4.37e-8, 2.16e-8 m, ratios 2.34, 2.03.
    """
    diffs = _successive_differences(0.9)
    ratios = [a / b for a, b in zip(diffs, diffs[1:])]
    assert all(r > 1.5 for r in ratios), f"differences {diffs}, ratios {ratios}"


def test_touching_start_hysteresis_does_not_converge():
    """Why the ramp is the default: the per-contact hysteresis (switch =
    "hysteresis", reload_speed_m_s = 1e-4) makes step-dependent decisions and
    stalls. Measured: differences 1.38e-7, 5.91e-8, 5.59e-8 m, ratios 2.34,
    1.06. If this starts to converge, the hysteresis has changed: revisit the
    Contact docstring."""
    diffs = _successive_differences(0.9, "hysteresis")
    ratios = [a / b for a, b in zip(diffs, diffs[1:])]
    assert min(ratios) < 1.3, f"differences {diffs}, ratios {ratios}"


@pytest.mark.skipif(not EVENT_EXISTS, reason="src/granpipe/kernels/event.py does not exist yet")
def test_event_agrees_with_verlet_on_touching_start():
    """The fast integrator reproduces the reference over the touching start's
    first 2 ms to within the reference's own dt-convergence spread."""
    window = {"periods": 1, "duration_s": CONVERGENCE_WINDOW_S}
    base = Scene().replace(observables={"impacts": False})
    ref, _ = run_kernel(base.replace(integration={"integrator": "verlet", "dt_s": 5.0e-9, **window}), progress=False)
    fast, _ = run_kernel(base.replace(integration={"integrator": "event", **window}), progress=False)
    coarse, _ = run_kernel(base.replace(integration={"integrator": "verlet", "dt_s": 4.0e-8, **window}), progress=False)
    spread = np.abs(coarse.x - ref.x).max()
    assert np.abs(fast.x - ref.x).max() <= max(spread, 1.0e-9)


# --- the ramp's cost in one isolated collision -----------------------------------

RAMP_CASES = [
    # integrator settings, partner, approach speed v [m/s], band width w [m/s]
    ({"integrator": "verlet", "dt_s": 2.0e-9}, "wall", 0.1, 0.01),
    ({"integrator": "verlet", "dt_s": 2.0e-9}, "grain", 0.1, 0.01),
    ({"integrator": "event", "contact_steps": 128}, "wall", 0.1, 0.01),
    ({"integrator": "event", "contact_steps": 128}, "grain", 0.1, 0.01),    # integrated: w/v > 1/128
    ({"integrator": "event", "contact_steps": 32}, "grain", 1.0, 0.03),     # closed form: w/v <= 1/32
]


@pytest.mark.parametrize("integration, partner, speed, width", RAMP_CASES)
def test_ramp_collision_energy_ratio(integration, partner, speed, width):
    """With the ramp of width w > 0 an isolated collision at approach speed v
    returns the kinetic-energy ratio eta_sep + C (w/v)^2 + O((w/v)^4),
    C = (1 - eta_sep)/4 + eta_sep J/2 (granpipe.kernels.event.ramp_collision_coefficients;
    (1 - eta_sep)/12 to first order in 1 - eta_sep, 0.2 % off at 0.9).

    w/v = 0.1 and 0.03 make the correction 8.4e-5 and 7.5e-6, far above the
    integrators' own error here (verlet dt = 2 ns: ~1e-10; event, 128 steps:
    ~1e-8; the closed-form pair: rounding), and the next order is negligible
    (a DOP853 solution at rtol 1e-13 matches C (w/v)^2 to 2e-8 relative at
    w/v = 0.1). Measured correction / predicted: verlet 1.00008, 1.00009;
    event 0.99984, 0.99984; closed form 1 - 4e-12.
    """
    eta = 0.9
    c_exact, _ = ramp_collision_coefficients(eta)
    assert abs(c_exact / ((1.0 - eta) / 12.0) - 1.0) < 0.01
    report = collide(partner, speed, integration=integration, eta_sep=eta, switch_width_m_s=width)
    predicted = c_exact * (width / speed) ** 2
    measured = report.kinetic_energy_ratio.measured - eta
    assert abs(measured / predicted - 1.0) < 1.0e-3, (measured, predicted)
    # the exact law (width 0) gives eta_sep itself, within the integrator's error
    exact = collide(partner, speed, integration=integration, eta_sep=eta)
    assert abs(exact.kinetic_energy_ratio.measured - eta) < 1.0e-3 * predicted


# --- elastic chain between static walls: bounded energy --------------------------

def _elastic_scene(integrator: str, periods: int) -> Scene:
    return Scene().replace(drive={"Gamma": 0.0}, contact={"eta_sep": 1.0},
                           initial={"velocities_m_s": [1.0, -0.5, 0.3, -1.0, 0.2]},
                           integration=integration_for(integrator, periods=periods),
                           observables={"episodes": False, "impacts": False})


def _check_elastic_energy_bounded(scene: Scene) -> None:
    """A symplectic step keeps a shadow energy exactly: the true energy at any
    instant (energy_start is sampled mid-contact as often as not) departs from
    its start by at most the in-contact error (pi dt / tau_min)^2 E_0, without
    growth. Measured: 3e-6 relative against a bound of 9e-5."""
    ds = simulate(scene, progress=False)
    e = ds.energy_start.values
    assert np.isfinite(e).all()
    assert (ds.dissipated_energy.values == 0.0).all() and (ds.wall_work.values == 0.0).all()
    bound = quadrature_factor(scene) * e[0]
    assert np.abs(e - e[0]).max() <= bound, f"drift {np.abs(e - e[0]).max():.3e} J > {bound:.3e} J"


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_elastic_static_walls_energy_bounded_short(integrator):
    _check_elastic_energy_bounded(_elastic_scene(integrator, 200))


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["event"])
def test_elastic_static_walls_energy_bounded_1e4_periods(integrator):
    """The issue's case: 10^4 periods (200 s at 50 Hz). The event integrator only:
    verlet would take 2e10 steps (~10 min); its bound is tested over 200 periods above."""
    _check_elastic_energy_bounded(_elastic_scene(integrator, 10_000))


# --- Newton's cradle ---------------------------------------------------------------

@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("eta_sep", [1.0, 0.9])
def test_newtons_cradle(eta_sep, integrator):
    """A striker hits four touching grains at rest, mid-tube, static walls.

    Exact: momentum (internal forces cancel pairwise). Elastic: kinetic energy
    after all contacts open. Hertz chains carry the pulse as a solitary wave, so
    the last grain leaves fastest with nearly all the energy, and the striker
    nearly stops (measured at eta_sep = 1: the last grain leaves with 97.6 % of
    the energy, the striker rebounds at 3.6 % of its speed; bounds 95 % and 10 %).
    """
    d, length, speed = 5.0e-3, 0.2, 0.5
    mid = length / 2
    x = [mid - d - 1.0e-4] + [mid + i * d for i in range(4)]
    scene = Scene.from_dict({
        "grains": {"N": 5}, "tube": {"length_m": length}, "drive": {"amplitude_m": 0.0},
        "contact": {"eta_sep": eta_sep},
        "initial": {"positions_m": x, "velocities_m_s": [speed, 0.0, 0.0, 0.0, 0.0]},
        "integration": {**integration_for(integrator), "dt_s": 1.0e-8, "periods": 1, "duration_s": 2.5e-3},
        "observables": {"impacts": False, "trajectory_windows": [[0, 1]], "trajectory_interval_s": 1.0e-6}})
    arr, _ = run_kernel(scene, progress=False)
    v = arr.v
    assert abs(v.sum() - speed) <= 1.0e-12 * speed, "momentum not conserved"
    assert (arr.cs[:, 0] == 0).all(), "a contact is still closed at the end"
    assert np.all(np.diff(v) >= 0), "grains behind overtake grains ahead: they would collide again"
    ke_ratio = float((v**2).sum() / speed**2)
    if eta_sep == 1.0:
        assert abs(ke_ratio - 1.0) <= quadrature_factor(scene), ke_ratio
        assert v[-1] ** 2 / speed**2 > 0.95
        assert abs(v[0]) < 0.1 * speed
    else:
        assert 0.5 < ke_ratio < 1.0
        assert v[-1] == v.max()
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)


# --- grazing wall impacts ------------------------------------------------------------

@pytest.mark.parametrize("wall_speed", [0.0, 0.3])
@pytest.mark.parametrize("approach", [1.0e-3, 1.0e-4])
def test_grazing_wall_impact_matches_hertz(approach, wall_speed):
    """A grain meets the wall at nearly the wall's own speed (approach 1e-3 or
    1e-4 m/s, wall at 0 or 0.3 m/s): the collision still obeys the closed form.

    Tolerances: the switch is located within a step, dt / tau in duration and
    10 (dt / tau)^2 in restitution (kernels/verlet.py); collide's wall moves
    sinusoidally, its speed departing from u by u (omega t)^2 / 2 over a contact
    of t = 1.5 tau, which relative to the approach speed is the second term
    (a factor 3 covers restitution and the squared energy ratio).
    """
    report = collide("wall", approach, wall_speed, integration={"integrator": "verlet"})
    tau = report.duration_s.closed_form
    dt = 1.0e-8
    omega = 2.0 * math.pi * 0.1
    wall_term = wall_speed * (omega * 1.5 * tau) ** 2 / 2.0 / approach
    assert report.duration_s.relative_error <= dt / tau + wall_term
    assert report.peak_overlap_m.relative_error <= dt / tau + wall_term
    assert report.velocity_restitution.relative_error <= 10 * (dt / tau) ** 2 + 3 * wall_term
    assert report.kinetic_energy_ratio.relative_error <= 10 * (dt / tau) ** 2 + 3 * 2 * wall_term


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_grazing_impact_in_vibrated_tube(integrator):
    """One grain leaves t = 0 touching the left wall at 1 - 1e-4 of the wall's
    peak speed: the decelerating wall grazes it. Invariants hold and the
    grazing contact is recorded with an approach speed far below v_0."""
    base = Scene().replace(grains={"N": 1})
    v0 = physics.derive(base).wall_speed_amplitude_m_s
    scene = traced(base.replace(initial={"velocities_m_s": [v0 * (1 - 1.0e-4)]},
                                integration=integration_for(integrator, periods=3)), 3)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    first = ds.isel(episode=0)
    assert int(first.episode_contact) == 0
    assert float(first.episode_entry_speed) < 1.0e-3 * v0


# --- no scene hangs the kernel (issue 21, item 2) --------------------------------------------------------

PRESSED = {"drive": {"Gamma": 2.0}, "effects": {"gravity": True, "gravity_m_s2": -200.0},
           "integration": {"integrator": "event", "periods": 3}}
"""Gravity (20 g against the walls' 2 g) holds the chain on the left wall."""


def test_pressed_chain_with_a_window_to_the_run_s_end_returns():
    """A trajectory window that ends where the run ends, a chain pressed on a wall
    by gravity (20 g against the walls' 6 g): the event integrator never returned
    here at 2480aa6, where the case was found (tests/test_continue.py); main
    (3a24131) returns, and now no sample bounds any move (granpipe.kernels.samples)."""
    scene = Scene.from_dict({**PRESSED, "drive": {"Gamma": 6.0},
                             "observables": {"trajectory_windows": [[2, 3]], "trajectory_interval_s": 2e-5}})
    ds = simulate(scene, progress=False)
    t = ds.time.values
    # 1000 intervals, or 1001 where the summed interval ends just below the window's end
    assert len(t) in (1000, 1001) and 3 / 50.0 - 2e-5 <= t[-1] < 3 / 50.0
    d = physics.derive(scene)
    # pressed: the left contact stays closed, near the Hertz overlap under the chain's
    # weight N m g (the walls' 6 g change that force by 30 %; measured: within 23 %)
    overlap = d.radius_m + ds.wall_position.values[:, 0] - ds.x.values[:, 0]
    static = (5 * d.mass_kg * 200.0 / d.k_wall) ** (2 / 3)
    assert np.abs(overlap / static - 1).max() < 0.3
    assert (ds.wall_force.values[:, 0] > 0).all()
    assert (np.diff(ds.x.values, axis=1) > 0).all()


def test_the_progress_guard_stops_a_stalled_kernel(monkeypatch):
    """Forced: with a bound of no moves in a row without progress, the first
    events that fall on one instant (the chain starts touching, at rest, under
    gravity) stop the run with an error that names the scene and the time."""
    import granpipe.simulate as simulate_module
    from granpipe.simulate import SimulationError

    monkeypatch.setattr(simulate_module, "stall_moves", lambda n_grains: 0)
    with pytest.raises(SimulationError, match=(
            r"simulation of N = 5, phi = 0.5, Gamma = 2, f = 50 Hz stopped at t = [0-9.e-]+ s: the event "
            r"integrator made no progress in simulated time in period \d+: 1 moves in a row left its time "
            r"unchanged")):
        simulate(Scene.from_dict(PRESSED), progress=False)


TOUCHING_UNDER_GRAVITY = {"drive": {"Gamma": 2.0}, "effects": {"gravity": True},
                          "integration": {"integrator": "event", "periods": 2}}
"""The default chain (grains touching, at rest) under 1 g at Gamma 2: found to hang
at 7882c2c. The grains pressed together at one speed started and ended a contact
at overlap 0 and rate 0 over and over (a Zeno cascade, 1e-22 to 1e-18 s a move),
before 1e-6 s of simulated time; Gamma 1.99 hung too, 1.9999 and 2.0001 did not."""


@pytest.mark.parametrize("gamma", [2.0, 1.99])
def test_touching_chain_under_gravity_does_not_hang(gamma):
    scene = traced(Scene.from_dict(TOUCHING_UNDER_GRAVITY).replace(drive={"Gamma": gamma}), 2)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    # a step is at least a graded fraction of a contact: 2 periods of this chain take
    # a few thousand steps (measured: 1e-4 s took 82), nowhere near a cascade's millions
    assert ds.attrs["kernel_steps"] < 200_000


ZENO_RULE = """
import sys
from granpipe.kernels import locate
from granpipe.kernels.layout import PHASE_BAND, PHASE_OPEN
original = locate.contact_event

def contact_event_ending_at_rate_zero(phase, d0, r0, d1, r1, h, dissipation, stepping):
    # the rule before the fix: a band contact at overlap 0 ends at rate 0 too
    if phase == PHASE_BAND and d0 <= 0.0 and r0 <= 0.0:
        return 0.0, locate.EV_END, PHASE_OPEN
    return original(phase, d0, r0, d1, r1, h, dissipation, stepping)

locate.contact_event = contact_event_ending_at_rate_zero
# a pure-Python kernel is slow: a bound of 4 unchanged moves, so 4,000 crawling ones
import granpipe.simulate
granpipe.simulate.stall_moves = lambda n_grains: 4
from granpipe.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_zeno_cascade_stops_with_an_error(tmp_path):
    """The progress guard counts moves that advance the clock by almost nothing
    (event.CRAWL_MOVES_PER_STALL times its bound of unchanged ones): with the old
    end rule put back (in a pure-Python kernel, NUMBA_DISABLE_JIT,
    where a function can be swapped), the cascade stops with NO_PROGRESS's
    message within seconds instead of running for ever."""
    import os
    import subprocess
    import sys

    scene = tmp_path / "scene.yaml"
    scene.write_text("drive: {Gamma: 2}\neffects: {gravity: true}\nintegration: {periods: 1}\n")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run([sys.executable, "-c", ZENO_RULE, "simulate", "--scene", str(scene),
                           "-o", str(tmp_path / "run.nc")],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr[-2000:]
    # the crawl bound fired (4,000 moves advancing by almost nothing), not the stall one (4)
    assert "made no progress in simulated time in period 0: 4001 moves in a row" in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "run.nc").exists()


def test_a_crawl_that_ends_by_itself_is_not_stopped():
    """A jammed chain under gravity with the sign switch and no dissipation makes
    27,003 moves in a row of almost no time near t = 1.5e-7 s, then goes on (found
    by a random scan of scenes): the crawl bound (832,000 here) lets it, as the
    guard before it did (0.13 s, 158,476 steps)."""
    scene = Scene.from_dict({"grains": {"N": 12}, "tube": {"phi": 0.97},
                             "drive": {"Gamma": 0.3, "frequency_Hz": 25.0},
                             "contact": {"switch": "hysteresis", "eta_sep": 1.0}, "effects": {"gravity": True},
                             "integration": {"integrator": "event", "periods": 5}})
    ds = simulate(scene, progress=False)
    assert ds.attrs["kernel_steps"] > 27_003
    assert np.isfinite(ds.energy_start.values).all()


@pytest.mark.parametrize("switch, eta_sep, gamma", [("hysteresis", 0.9, 0.0), ("ramp", 1.0, 0.0),
                                                    ("hysteresis", 0.9, 1.98), ("ramp", 1.0, 5.0)])
def test_a_chain_at_rest_under_gravity_settles(switch, eta_sep, gamma):
    """The touching start under gravity without a ramp band (the sign switch, or the
    ramp without dissipation): a contact that starts at rest, pressed on, switched to
    separation at once and ended at once, over and over, and the run stopped with
    NO_PROGRESS at t = 0 (Gamma 0) or within 3e-8 s (found by benchmarks/scan_scenes.py
    at 9833cb6). Now it runs, keeps the invariants, and at Gamma 0 the chain rests
    on the left wall: with dissipation every grain is slower than 1 mm/s at the end
    (without it the chain keeps oscillating on the wall, its energy balance closed)."""
    scene = traced(Scene.from_dict({"drive": {"Gamma": gamma}, "effects": {"gravity": True},
                                    "contact": {"switch": switch, "eta_sep": eta_sep},
                                    "integration": {"integrator": "event", "periods": 3}}), 3)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    if gamma == 0.0 and eta_sep < 1.0:
        assert np.abs(ds.final_v.values).max() < 1e-3


@pytest.mark.parametrize("contact", [{"switch": "hysteresis"}, {"switch": "ramp", "switch_width_m_s": 0.0}])
def test_a_falling_chain_that_lands_on_itself_goes_on(contact):
    """The touching start under gravity with the sign switch or the hysteresis (found
    by benchmarks/scan_scenes.py, the one scene of its draws that still stopped):
    grain 0 rests on the left wall, the grains above it fall together, and contact 2
    started at overlap 0 with a rate below 0 by rounding (-4e-23 m/s) while the
    step's end had it pressed on. It switched to separation at once and ended at
    once, 128,000 times 4e-20 s apart, and the run stopped with NO_PROGRESS at
    t = 1.8e-8 s. Now such a contact switches at once only if it is inside or its
    rate stays at or below the exit over the step (kernels/locate.py)."""
    scene = traced(Scene.from_dict({"grains": {"N": 5}, "tube": {"phi": 0.7},
                                    "drive": {"Gamma": 40.0, "frequency_Hz": 25.0},
                                    "contact": {**contact, "eta_sep": 0.5}, "effects": {"gravity": True},
                                    "integration": {"integrator": "event", "periods": 1, "contact_steps": 64}}), 1)
    ds = simulate(scene, progress=False)
    check_invariants(scene, ds)
    # a period of this chain takes some 130,000 steps (5 periods: 646,407), not a cascade's millions
    assert ds.attrs["kernel_steps"] < 400_000


# Found by benchmarks/scan_scenes.py (seeds 2187 and 2412): elastic grains that
# the walls' 6 and 2.5 m/s accelerate past 20 m/s in a long tube. The overlap is
# the collision's own (16 and 64 contact steps and Verlet at 1e-8 s peaked
# at 5.039% of d), so the message must not send the user to the step.
DEEP_OVERLAPS = {
    "pair": ({"grains": {"N": 3}, "tube": {"phi": 0.05}, "drive": {"Gamma": 40.0, "frequency_Hz": 10.0},
              "contact": {"switch": "hysteresis", "eta_sep": 1.0}, "integration": {"periods": 1, "contact_steps": 16}},
             "overlap of grains 1 and 2"),
    "wall": ({"grains": {"N": 3}, "tube": {"phi": 0.05}, "drive": {"Gamma": 40.0, "frequency_Hz": 25.0},
              "contact": {"eta_sep": 1.0}, "integration": {"periods": 4}},
             "grain 0 entered the left wall"),
}


@pytest.mark.parametrize("case", list(DEEP_OVERLAPS))
def test_an_overlap_past_the_limit_names_the_limit_and_the_collision_s_speed(case):
    """The message gives the speed of a free collision that goes as deep (grain-grain
    or grain-wall stiffness and reduced mass): the same run with a higher limit
    shows that collision, and its entry speed is that speed, a little more (its
    peak lies past the limit's crossing). A grain pair's reduced mass taken for a
    grain's, or the other contact's stiffness, would be off by 2^(1/2) or 2^(1/4)."""
    spec, names = DEEP_OVERLAPS[case]
    scene = Scene.from_dict(spec)
    with pytest.raises(granpipe.simulate.SimulationError) as stopped:
        simulate(scene, progress=False)
    message = str(stopped.value)
    assert names in message and "integration.max_overlap_fraction = 0.05" in message
    assert "not an integration error" in message and "step" not in message
    at_s = float(re.search(r"stopped at t = (\S+) s", message).group(1))
    speed = float(re.search(r"goes that deep at (\S+) m/s", message).group(1))
    allowed = simulate(scene.replace(integration={"max_overlap_fraction": 0.3}), progress=False)
    contact = 0 if case == "wall" else 2
    hit = ((allowed.episode_contact.values == contact) & (allowed.episode_start.values < at_s)
           & (allowed.episode_end.values > at_s))
    assert hit.sum() == 1
    entry = abs(float(allowed.episode_entry_speed.values[hit][0]))
    assert 0.95 * entry < speed <= entry
