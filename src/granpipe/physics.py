"""Derived quantities and closed-form theory (SPEC section 2), in one place.

Everything is SI: metres, seconds, kilograms, newtons, joules. Functions are
pure; :func:`derive` collects what a kernel needs from a scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

G_STANDARD_M_S2 = 9.81
"""The g of the paper's Gamma = A (2 pi f)^2 / g [m/s^2]."""



def _beta(a: float, b: float) -> float:
    return math.gamma(a) * math.gamma(b) / math.gamma(a + b)


# The Hertz collision in units of delta_max / u (u the approach speed): with
# x = delta / delta_max the energy reads (dx/ds)^2 = 1 - x^2.5, so
HERTZ_TIME_TO_PEAK = 0.4 * _beta(0.4, 0.5)
"""Time from contact to the peak overlap, int_0^1 dx / sqrt(1 - x^2.5) = 1.4716..."""
HERTZ_ELASTIC_WEIGHT = 0.4 * _beta(1.4, 0.5)
"""Time integral of x^2.5 over the compression, int_0^1 x^2.5 / sqrt(1 - x^2.5) dx."""
HERTZ_DURATION_COEFF = 2.0 * HERTZ_TIME_TO_PEAK
"""Exact coefficient of the elastic Hertz duration, (4/5) sqrt(pi) Gamma(2/5) / Gamma(9/10)
= 2.9432... (the paper rounds to 2.94): compression and its mirror image."""


def grain_mass_kg(diameter_m: float, density_kg_m3: float) -> float:
    return density_kg_m3 * math.pi * diameter_m**3 / 6.0


def plane_strain_modulus_Pa(youngs_modulus_Pa: float, poisson_ratio: float) -> float:
    """Y = E / (1 - nu^2)."""
    return youngs_modulus_Pa / (1.0 - poisson_ratio**2)


def hertz_stiffness(y_i: float, y_j: float, r_i: float, r_j: float) -> float:
    """k_n = (4/3) Y_i Y_j / (Y_i + Y_j) sqrt(R_i R_j / (R_i + R_j)) [N/m^1.5].

    ``r_j = math.inf`` gives the wall partner (infinite radius, same material).
    """
    reduced_radius = r_i if math.isinf(r_j) else r_i * r_j / (r_i + r_j)
    return (4.0 / 3.0) * y_i * y_j / (y_i + y_j) * math.sqrt(reduced_radius)


def amplitude_from_gamma_m(gamma: float, frequency_Hz: float) -> float:
    return gamma * G_STANDARD_M_S2 / (2.0 * math.pi * frequency_Hz) ** 2


def gamma_from_amplitude(amplitude_m: float, frequency_Hz: float) -> float:
    return amplitude_m * (2.0 * math.pi * frequency_Hz) ** 2 / G_STANDARD_M_S2


def peak_overlap_m(stiffness: float, reduced_mass_kg: float, speed_m_s: float) -> float:
    """delta_max = (5 mu v^2 / (4 k))^(2/5) of a Hertz collision at speed v."""
    return (5.0 * reduced_mass_kg * speed_m_s**2 / (4.0 * stiffness)) ** 0.4


def impact_speed_for_overlap_m_s(stiffness: float, reduced_mass_kg: float, overlap_m: float) -> float:
    """The speed of the Hertz collision whose peak overlap is overlap_m, peak_overlap_m's
    inverse: v = (4 k delta^(5/2) / (5 mu))^(1/2)."""
    return math.sqrt(4.0 * stiffness * overlap_m**2.5 / (5.0 * reduced_mass_kg))


def elastic_duration_s(stiffness: float, reduced_mass_kg: float, speed_m_s: float) -> float:
    """tau_el = 2.9432 (4 k / (5 mu))^(-2/5) v^(-1/5) = 2.9432 delta_max / v."""
    return HERTZ_DURATION_COEFF * peak_overlap_m(stiffness, reduced_mass_kg, speed_m_s) / speed_m_s


def contact_duration_s(stiffness: float, reduced_mass_kg: float, speed_m_s: float,
                       eta_sep: float) -> float:
    """Duration with dissipation: separation along eta_sep k is slower,
    tau = tau_el (1 + eta_sep^(-1/2)) / 2."""
    return elastic_duration_s(stiffness, reduced_mass_kg, speed_m_s) * (1.0 + eta_sep**-0.5) / 2.0


def velocity_restitution(eta_sep: float) -> float:
    """Exit over entry speed: sqrt(eta_sep) (the energy returned is eta_sep times the stored)."""
    return math.sqrt(eta_sep)


def dynamical_clearance_m(n_grains: int, diameter_m: float, phi: float, amplitude_m: float) -> float:
    """L_C = L_c + 2 A = (1/phi - 1) N d + 2 A."""
    return (1.0 / phi - 1.0) * n_grains * diameter_m + 2.0 * amplitude_m


def free_flight_speed_m_s(clearance_m: float, frequency_Hz: float) -> float:
    """v_g = 2 L_C f: crossing the dynamical clearance twice per period."""
    return 2.0 * clearance_m * frequency_Hz


def master_equation_energy_J(n_resonant: float, mass_kg: float, n_grains: int, diameter_m: float,
                             phi: float, amplitude_m: float, frequency_Hz: float) -> float:
    """E_t = n m v_g^2 / 2 = 2 n N^2 m d^2 f^2 [(1/phi - 1) + 2A/(N d)]^2."""
    v_g = free_flight_speed_m_s(
        dynamical_clearance_m(n_grains, diameter_m, phi, amplitude_m), frequency_Hz)
    return 0.5 * n_resonant * mass_kg * v_g**2


@dataclass(frozen=True)
class Derived:
    """What a scene implies, computed once [SI units]."""

    mass_kg: float
    radius_m: float
    k_grain: float          # grain-grain Hertz stiffness [N/m^1.5]
    k_wall: float           # grain-wall Hertz stiffness [N/m^1.5]
    length_m: float         # tube length L
    phi: float
    amplitude_m: float
    Gamma: float
    frequency_Hz: float
    period_s: float
    omega_rad_s: float
    wall_speed_amplitude_m_s: float   # v_0 = 2 pi A f
    clearance_m: float                # L_c = L - N d
    dynamical_clearance_m: float      # L_C = L_c + 2 A
    free_flight_speed_m_s: float      # v_g = 2 L_C f
    fastest_impact_m_s: float         # guard estimate, see :func:`fastest_impact_speed_m_s`
    shortest_contact_s: float         # elastic duration at that speed, stiffest partner

    def collision_constants(self, partner: str) -> tuple[float, float]:
        """(stiffness [N/m^1.5], reduced mass [kg]) of a grain's collision with a
        ``"wall"`` (infinitely heavy) or another ``"grain"``."""
        return (self.k_wall, self.mass_kg) if partner == "wall" else (self.k_grain, self.mass_kg / 2.0)

    def as_attrs(self) -> dict[str, float]:
        return {f"derived_{k}": float(v) for k, v in self.__dict__.items()}


def fastest_impact_speed_m_s(wall_speed_amplitude_m_s: float, free_flight_speed: float) -> float:
    """A generous bound on impact speeds for the step guard: a grain leaving a
    wall at up to twice the wall's peak speed plus the free-flight speed, met
    head-on by a wall at its peak speed."""
    return 3.0 * wall_speed_amplitude_m_s + free_flight_speed


def derive(scene) -> Derived:
    g = scene.grains
    radius = g.diameter_m / 2.0
    y = plane_strain_modulus_Pa(g.youngs_modulus_Pa, g.poisson_ratio)
    mass = grain_mass_kg(g.diameter_m, g.density_kg_m3)
    k_grain = hertz_stiffness(y, y, radius, radius)
    k_wall = hertz_stiffness(y, y, radius, math.inf)
    if scene.tube.phi is not None:
        phi = scene.tube.phi
        length = g.N * g.diameter_m / phi
    else:
        length = scene.tube.length_m
        phi = g.N * g.diameter_m / length
    f = scene.drive.frequency_Hz
    if scene.drive.Gamma is not None:
        gamma = scene.drive.Gamma
        amplitude = amplitude_from_gamma_m(gamma, f)
    else:
        amplitude = scene.drive.amplitude_m
        gamma = gamma_from_amplitude(amplitude, f)
    if not scene.effects.wall_motion:
        amplitude_eff = 0.0
    else:
        amplitude_eff = amplitude
    omega = 2.0 * math.pi * f
    v0 = omega * amplitude_eff
    clearance = length - g.N * g.diameter_m
    dyn_clearance = clearance + 2.0 * amplitude_eff
    v_g = free_flight_speed_m_s(dyn_clearance, f)
    v_fast = fastest_impact_speed_m_s(v0, v_g)
    if scene.initial.velocities_m_s is not None:
        v_fast += 2.0 * max(abs(v) for v in scene.initial.velocities_m_s)
    if scene.effects.gravity:
        v_fast += math.sqrt(2.0 * abs(scene.effects.gravity_m_s2) * length)
    shortest = min(elastic_duration_s(k_wall, mass, v_fast),
                   elastic_duration_s(k_grain, mass / 2.0, 2.0 * v_fast))
    return Derived(
        mass_kg=mass, radius_m=radius, k_grain=k_grain, k_wall=k_wall,
        length_m=length, phi=phi, amplitude_m=amplitude_eff, Gamma=gamma if scene.effects.wall_motion else 0.0,
        frequency_Hz=f, period_s=1.0 / f, omega_rad_s=omega, wall_speed_amplitude_m_s=v0,
        clearance_m=clearance, dynamical_clearance_m=dyn_clearance, free_flight_speed_m_s=v_g,
        fastest_impact_m_s=v_fast, shortest_contact_s=shortest,
    )


def initial_positions_m(scene) -> list[float]:
    """Grain centres of the paper's initial state: touching, leftmost on the left wall at x = 0."""
    if scene.initial.positions_m is not None:
        return list(scene.initial.positions_m)
    d = scene.grains.diameter_m
    return [d / 2.0 + i * d for i in range(scene.grains.N)]


def check_initial_positions(scene) -> None:
    """Given positions must be ordered and inside the tube with no overlap."""
    from granpipe.scene import SceneError

    x = list(scene.initial.positions_m)
    d = scene.grains.diameter_m
    length = derive(scene).length_m
    for i, xi in enumerate(x):
        if xi < d / 2.0 or xi > length - d / 2.0:
            raise SceneError(
                f"initial.positions_m[{i}] = {xi!r}: must lie in [d/2, L - d/2] = [{d / 2:g}, {length - d / 2:g}] m")
    for i in range(len(x) - 1):
        if x[i + 1] - x[i] < d * (1.0 - 1e-9):  # allow rounding of touching positions
            raise SceneError(
                f"initial.positions_m[{i + 1}] = {x[i + 1]!r}: grains must not overlap "
                f"(needs x[{i + 1}] - x[{i}] >= d = {d:g} m)")


MAX_STEPS_PER_PERIOD = 1.0e9
"""The most fixed steps one period may take. A period is the shortest kernel
call, and SIGINT and SIGTERM act between calls (granpipe.simulate.CHUNK_S):
1e9 steps are 30-100 s of kernel time; a dt of 1e-15 s, 2e13 steps a period,
could not be stopped but by SIGKILL."""


def check_resolvable(scene, derived: Derived | None = None) -> None:
    """Refuse, before running, a fixed step that resolves the shortest expected
    contact with fewer than ``integration.min_steps_per_contact`` steps, or
    that makes a period (or the run, if shorter) longer than
    :data:`MAX_STEPS_PER_PERIOD` steps (``derived``: the scene's
    :func:`derive`, if at hand)."""
    from granpipe.scene import SceneError

    integ = scene.integration
    if integ.integrator != "verlet":
        return
    derived = derived if derived is not None else derive(scene)
    first_call_s = derived.period_s if integ.duration_s is None else min(derived.period_s, integ.duration_s)
    if first_call_s / integ.dt_s > MAX_STEPS_PER_PERIOD * (1.0 + 1e-9):
        raise SceneError(
            f"integration.dt_s = {integ.dt_s!r}: must be >= {first_call_s / MAX_STEPS_PER_PERIOD:.3g} s; "
            f"the first {first_call_s:.3g} s (a period, or the run if shorter) would take "
            f"{first_call_s / integ.dt_s:.3g} steps, more than {MAX_STEPS_PER_PERIOD:.0e}, and a run stops "
            "for Ctrl-C or SIGTERM only between periods")
    steps = derived.shortest_contact_s / integ.dt_s
    if steps < integ.min_steps_per_contact:
        limit = derived.shortest_contact_s / integ.min_steps_per_contact
        raise SceneError(
            f"integration.dt_s = {integ.dt_s!r}: must be <= {limit:.3g} s to resolve the shortest "
            f"expected contact ({derived.shortest_contact_s:.3g} s at {derived.fastest_impact_m_s:.3g} m/s) "
            f"with >= {integ.min_steps_per_contact} steps (integration.min_steps_per_contact)")
