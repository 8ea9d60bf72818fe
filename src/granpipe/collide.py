"""One collision, measured against its closed form (SPEC section 2).

A calibration tool: :func:`collide` runs a single grain-wall or grain-grain
collision with any integrator and returns the measured and closed-form
duration, velocity restitution, kinetic-energy ratio and peak overlap with
their relative errors.

A wall moving at constant speed u is the scene's sinusoidal wall at a drive
of 0.1 Hz met at its zero crossing (A = u / omega): over a contact of ~50 us
its speed departs from u by u (omega t)^2 / 2 < 1e-12 u, far below every
tolerance, and the collision exercises the moving-wall code of the kernel.

The switch of eta is the paper's exact law by default: ``switch_width_m_s = 0``
(contact.switch = "ramp" at width 0, a discontinuous sign switch, which the
event integrator locates exactly at overlap rate 0), so that the closed forms
are exact. A caller may pass a width w > 0 to measure what the scene default
ramp costs in one collision; the closed-form values stay those of the exact
law, and the kinetic-energy ratio then exceeds eta_sep by
C (w / v)^2 (granpipe.kernels.contact.ramp_collision_coefficients).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from granpipe import physics
from granpipe.scene import Contact, Scene, SceneError

SLOW_DRIVE_HZ = 0.1
PARTNERS = ("wall", "grain")


@dataclass(frozen=True)
class Measure:
    measured: float
    closed_form: float

    @property
    def relative_error(self) -> float:
        return abs(self.measured - self.closed_form) / abs(self.closed_form)


@dataclass(frozen=True)
class CollisionReport:
    partner: str
    speed_m_s: float
    wall_speed_m_s: float
    integrator: str
    wall_clock_s: float
    duration_s: Measure
    velocity_restitution: Measure
    kinetic_energy_ratio: Measure
    peak_overlap_m: Measure

    def to_dict(self) -> dict:
        out = {k: v for k, v in asdict(self).items() if not isinstance(v, dict)}
        for name in ("duration_s", "velocity_restitution", "kinetic_energy_ratio", "peak_overlap_m"):
            m = getattr(self, name)
            out[name] = {"measured": m.measured, "closed_form": m.closed_form,
                         "relative_error": m.relative_error}
        return out


def collision_scene(partner: str, speed_m_s: float, wall_speed_m_s: float = 0.0,
                    integration: dict | None = None, grains: dict | None = None,
                    eta_sep: float = Contact.eta_sep, switch_width_m_s: float = 0.0) -> Scene:
    """The scene of one collision at approach speed ``speed_m_s`` [m/s].

    wall: one grain touching the left wall at t = 0, approaching it at
    ``speed_m_s`` relative to the wall, which moves towards the grain at
    ``wall_speed_m_s``. grain: two grains touching at t = 0 in the middle of a
    long tube with static walls, approaching each other at ``speed_m_s``.
    ``switch_width_m_s``: the ramp's band width [m/s], 0 (default) for the exact law.
    """
    if partner not in PARTNERS:
        raise SceneError(f"partner = {partner!r}: must be one of {', '.join(PARTNERS)}")
    if not (isinstance(speed_m_s, (int, float)) and speed_m_s > 0 and math.isfinite(speed_m_s)):
        raise SceneError(f"speed = {speed_m_s!r}: must be a finite number > 0 [m/s]")
    if partner == "grain" and wall_speed_m_s != 0.0:
        raise SceneError(f"wall_speed = {wall_speed_m_s!r}: only a wall collision has a wall speed")
    grains = {"N": 1 if partner == "wall" else 2, **(grains or {})}
    d = grains.get("diameter_m", 5.0e-3)
    length = 0.1
    base = {
        "grains": grains,
        "tube": {"length_m": length},
        "contact": {"eta_sep": eta_sep, "switch": "ramp", "switch_width_m_s": switch_width_m_s},
        "observables": {"energy": False, "impacts": False, "episodes": True},
    }
    if partner == "wall":
        omega = 2.0 * math.pi * SLOW_DRIVE_HZ
        base["drive"] = {"amplitude_m": abs(wall_speed_m_s) / omega, "frequency_Hz": SLOW_DRIVE_HZ}
        base["effects"] = {"wall_motion": wall_speed_m_s != 0.0}
        base["initial"] = {"positions_m": [d / 2.0], "velocities_m_s": [wall_speed_m_s - speed_m_s]}
        if wall_speed_m_s < 0:
            raise SceneError(f"wall_speed = {wall_speed_m_s!r}: must be >= 0 (towards the grain) [m/s]")
    else:
        base["drive"] = {"amplitude_m": 0.0, "frequency_Hz": SLOW_DRIVE_HZ}
        base["effects"] = {"wall_motion": False}
        base["initial"] = {"positions_m": [length / 2 - d / 2, length / 2 + d / 2],
                           "velocities_m_s": [speed_m_s / 2.0, -speed_m_s / 2.0]}
    scene = Scene.from_dict(base)
    d_ = physics.derive(scene)
    k, mu = d_.collision_constants(partner)
    duration = physics.contact_duration_s(k, mu, speed_m_s, eta_sep)
    integ = {"periods": 1, "duration_s": 1.5 * duration, **(integration or {})}
    scene = scene.replace(integration=integ)
    _check_peak_overlap(scene, k, mu, speed_m_s)
    return scene


def _check_peak_overlap(scene: Scene, stiffness: float, reduced_mass_kg: float, speed_m_s: float) -> None:
    """Refuse, before the run, a collision whose closed-form peak overlap passes
    integration.max_overlap_fraction: the run would stop at the limit."""
    fraction = scene.integration.max_overlap_fraction
    diameter = scene.grains.diameter_m
    peak = physics.peak_overlap_m(stiffness, reduced_mass_kg, speed_m_s)
    if peak > fraction * diameter:
        fastest = physics.impact_speed_for_overlap_m_s(stiffness, reduced_mass_kg, fraction * diameter)
        raise SceneError(f"speed = {speed_m_s!r}: a collision at {speed_m_s:g} m/s presses {peak / diameter:.3g} d "
                         f"deep, beyond integration.max_overlap_fraction = {fraction:g}; at that limit the speed "
                         f"must be <= {fastest:.4g} m/s (a higher limit, below 0.5, allows more)")


def collide(partner: str = "wall", speed_m_s: float = 1.0, wall_speed_m_s: float = 0.0,
            integration: dict | None = None, grains: dict | None = None,
            eta_sep: float = Contact.eta_sep, switch_width_m_s: float = 0.0) -> CollisionReport:
    """Run one collision and compare it with the closed-form Hertz results.

    ``switch_width_m_s`` is the width of the ramp of eta [m/s]; the default 0 is
    the paper's exact law, the one the closed forms hold for (module docstring).
    """
    # here, not at the top: collision_scene serves the workflow's parse step (granpipe.counts)
    from granpipe.kernels import layout as L
    from granpipe.simulate import run_kernel

    scene = collision_scene(partner, speed_m_s, wall_speed_m_s, integration, grains, eta_sep,
                            switch_width_m_s)
    run, wall_s = run_kernel(scene, progress=False)
    episodes = run.recordings.counts[L.RC_EPISODES]
    if episodes != 1:
        raise RuntimeError(f"expected one contact episode, the run recorded {episodes}")
    ep = run.recordings.episodes[0]
    d = run.derived
    k, mu = d.collision_constants(partner)
    restitution = ep[L.EP_EXIT_SPEED] / ep[L.EP_ENTRY_SPEED]
    e = physics.velocity_restitution(eta_sep)
    # The energy ratio comes from the final velocities, independently of the
    # episode's overlap rates: relative motion in the wall's or the pair's frame.
    end_s = scene.integration.duration_s
    if partner == "wall":
        wall_v = d.wall_speed_amplitude_m_s * math.cos(d.omega_rad_s * end_s)
        exit_relative = run.state.v[0] - wall_v
    else:
        exit_relative = run.state.v[1] - run.state.v[0]
    energy_ratio = exit_relative**2 / speed_m_s**2
    return CollisionReport(
        partner=partner, speed_m_s=speed_m_s, wall_speed_m_s=wall_speed_m_s,
        integrator=scene.integration.integrator, wall_clock_s=wall_s,
        duration_s=Measure(ep[L.EP_END] - ep[L.EP_START],
                           physics.contact_duration_s(k, mu, speed_m_s, eta_sep)),
        velocity_restitution=Measure(restitution, e),
        kinetic_energy_ratio=Measure(energy_ratio, eta_sep),
        peak_overlap_m=Measure(ep[L.EP_MAX_OVERLAP], physics.peak_overlap_m(k, mu, speed_m_s)),
    )
