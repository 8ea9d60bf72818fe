"""The compiled contact law (granpipe.kernels.contact) against closed forms and
independent computations: physics.py's formulas, numerical quadrature of the
Hertz integrals, a fine Runge-Kutta solution of one collision, and finite
differences of the derivatives the energy integrals use.

Tolerances: the kernel functions and physics.py evaluate the same formula in
another order, so they agree to a few ulp (1e-14); the Gauss quadratures are
converged to 1e-13 and 1e-10 is asserted; the collision ODE (5e4 RK4 steps)
agrees with the closed forms to 1e-12 (measured), 1e-9 asserted; central
differences with step 1e-6 of the scale err by ~1e-12 relative, so 1e-8 is
asserted. A wrong factor (1.5 for 2.5, a missing eta) is an O(1) error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granpipe import physics
from granpipe.kernels import contact as law
from granpipe.kernels.layout import PHASE_BAND, PHASE_COMPRESSION, PHASE_SEPARATION
from granpipe.scene import Scene

DERIVED = physics.derive(Scene())
K_WALL, K_GRAIN, MASS = DERIVED.k_wall, DERIVED.k_grain, DERIVED.mass_kg
PARTNERS = [("wall", K_WALL, MASS), ("grain", K_GRAIN, MASS / 2.0)]


def _gauss(f, a: float, b: float, points: int = 200) -> float:
    x, w = np.polynomial.legendre.leggauss(points)
    s = 0.5 * (b - a) * x + 0.5 * (a + b)
    return 0.5 * (b - a) * float(np.sum(w * f(s)))


def test_duration_coefficient_is_twice_the_time_to_peak():
    """One home: the duration is the compression and its mirror image, and the
    integral int_0^1 dx / sqrt(1 - x^2.5) is the time to peak in units of delta_max / u."""
    assert physics.HERTZ_DURATION_COEFF == 2.0 * physics.HERTZ_TIME_TO_PEAK
    exact = 0.8 * math.sqrt(math.pi) * math.gamma(0.4) / math.gamma(0.9)
    assert physics.HERTZ_DURATION_COEFF == pytest.approx(exact, rel=1e-15)
    # x = 1 - s^2 removes the endpoint singularity
    time_to_peak = _gauss(lambda s: 2 * s / np.sqrt(1 - (1 - s * s) ** 2.5), 0.0, 1.0)
    elastic = _gauss(lambda s: 2 * s * (1 - s * s) ** 2.5 / np.sqrt(1 - (1 - s * s) ** 2.5), 0.0, 1.0)
    assert physics.HERTZ_TIME_TO_PEAK == pytest.approx(time_to_peak, rel=1e-10)
    assert physics.HERTZ_ELASTIC_WEIGHT == pytest.approx(elastic, rel=1e-10)


@pytest.mark.parametrize("partner, k, mu", PARTNERS)
@pytest.mark.parametrize("speed", [0.01, 1.0, 30.0])
def test_collision_scales_match_physics(partner, k, mu, speed):
    assert law.peak_overlap(k, mu, speed) == pytest.approx(physics.peak_overlap_m(k, mu, speed), rel=1e-14)
    assert law.elastic_duration(k, mu, speed) == pytest.approx(
        physics.elastic_duration_s(k, mu, speed), rel=1e-14)
    assert law.collision_duration(k, mu, speed, 0.9) == pytest.approx(
        physics.contact_duration_s(k, mu, speed, 0.9), rel=1e-14)
    assert law.elastic_duration(k, mu, 0.0) == math.inf
    # the speed whose collision peaks at that overlap: the inverse, not another law
    assert physics.impact_speed_for_overlap_m_s(k, mu, physics.peak_overlap_m(k, mu, speed)) == pytest.approx(
        speed, rel=1e-14)


def test_stiffness_per_contact():
    n = 4
    assert [law.stiffness_of(c, n, K_GRAIN, K_WALL) for c in range(n + 1)] == [K_WALL] + [K_GRAIN] * 3 + [K_WALL]
    assert [law.reduced_mass_of(c, n, MASS, MASS / 2) for c in range(n + 1)] == [MASS] + [MASS / 2] * 3 + [MASS]
    assert K_WALL == pytest.approx(physics.hertz_stiffness(1e10 / 0.91, 1e10 / 0.91, 2.5e-3, math.inf))


def test_geometry_of_contacts():
    x = np.array([0.0024, 0.0073, 0.0150])
    v = np.array([1.0, -0.5, 0.25])
    xl, xr, vw, r = 0.0, 0.0174, 0.3, 2.5e-3
    d, rate = law.overlap(0, 3, x, v, r, 2 * r, xl, xr, vw)
    assert (d, rate) == pytest.approx((1e-4, vw - 1.0))
    d, rate = law.overlap(1, 3, x, v, r, 2 * r, xl, xr, vw)
    assert (d, rate) == pytest.approx((1e-4, 1.5))
    d, rate = law.overlap(3, 3, x, v, r, 2 * r, xl, xr, vw)
    assert (d, rate) == pytest.approx((1e-4, 0.25 - vw))
    assert [law.closing_rate(c, 3, v, vw) for c in range(4)] == pytest.approx([vw - 1.0, 1.5, -0.75, 0.25 - vw])


def test_force_energy_and_stiffness_are_one_law():
    """The stored energy is the integral of the force; the stiffness its derivative."""
    k, d = K_GRAIN, 3e-6
    assert law.elastic_force(k, d) == pytest.approx(k * d**1.5, rel=1e-15)
    assert law.stored_energy(k, d) == pytest.approx(_gauss(lambda s: k * s**1.5, 0.0, d), rel=1e-12)
    assert law.stored_energy_at(law.elastic_force(k, d), d) == pytest.approx(law.stored_energy(k, d), rel=1e-15)
    eps = 1e-6 * d
    slope = (law.elastic_force(k, d + eps) - law.elastic_force(k, d - eps)) / (2 * eps)
    assert law.stiffness(k, math.sqrt(d)) == pytest.approx(slope, rel=1e-8)
    assert law.elastic_force_at(k, d, math.sqrt(d)) == law.elastic_force(k, d)


def test_ramp_eta_and_its_slope():
    eta, hw = 0.9, 5e-4
    assert law.ramp_eta(hw, eta, hw) == 1.0 and law.ramp_eta(-hw, eta, hw) == pytest.approx(eta)
    assert law.ramp_eta(0.0, eta, hw) == pytest.approx(0.95) and law.ramp_eta(1.0, eta, hw) == 1.0
    # width 0: the sign of the rate
    assert (law.ramp_eta(1e-9, eta, 0.0), law.ramp_eta(-1e-9, eta, 0.0), law.ramp_eta(0.0, eta, 0.0)) == (
        1.0, pytest.approx(eta), pytest.approx(0.95))
    rate, eps = 1e-4, 1e-9
    value, slope = law.eta_and_slope(PHASE_BAND, rate, eta, hw)
    assert value == law.ramp_eta(rate, eta, hw)
    assert slope == pytest.approx((law.ramp_eta(rate + eps, eta, hw) - law.ramp_eta(rate - eps, eta, hw)) / (2 * eps),
                                  rel=1e-6)
    assert law.eta_and_slope(PHASE_SEPARATION, rate, eta, hw) == (eta, 0.0)
    assert law.eta_and_slope(PHASE_COMPRESSION, -rate, eta, hw) == (1.0, 0.0)


def test_hysteresis_switch():
    assert law.hysteresis_phase(PHASE_COMPRESSION, -1e-9, 1e-4) == PHASE_SEPARATION
    assert law.hysteresis_phase(PHASE_COMPRESSION, 0.0, 1e-4) == PHASE_COMPRESSION
    assert law.hysteresis_phase(PHASE_SEPARATION, 5e-5, 1e-4) == PHASE_SEPARATION
    assert law.hysteresis_phase(PHASE_SEPARATION, 2e-4, 1e-4) == PHASE_COMPRESSION


def _along(t, d0, rate, acc, eta0, eta_rate):
    """An overlap, its rate and eta along a quadratic path at time t."""
    return d0 + rate * t + 0.5 * acc * t * t, rate + acc * t, eta0 + eta_rate * t


def test_time_derivatives_of_the_energy_integrals():
    """force_and_rate and band_dissipation_rate return d/dt of what they integrate."""
    k, d0, rate, acc, eta0, eta_rate = K_WALL, 2e-6, 0.3, -4e3, 0.93, 50.0
    dt = 1e-6 * d0 / rate

    def force(t):
        d, _, eta = _along(t, d0, rate, acc, eta0, eta_rate)
        return law.force_and_rate(eta, eta_rate, k, d, math.sqrt(d), 0.0)[0]

    def dissipation(t):
        d, r, eta = _along(t, d0, rate, acc, eta0, eta_rate)
        return law.band_dissipation_rate(eta, eta_rate, k, d, math.sqrt(d), r, acc)[0]

    f, df = law.force_and_rate(eta0, eta_rate, k, d0, math.sqrt(d0), rate)
    assert f == pytest.approx(eta0 * k * d0**1.5, rel=1e-15)
    assert df == pytest.approx((force(dt) - force(-dt)) / (2 * dt), rel=1e-8)
    q, dq = law.band_dissipation_rate(eta0, eta_rate, k, d0, math.sqrt(d0), rate, acc)
    assert q == pytest.approx(-(law.elastic_force(k, d0) - f) * rate, rel=1e-14)
    assert dq == pytest.approx((dissipation(dt) - dissipation(-dt)) / (2 * dt), rel=1e-8)


def test_separation_dissipation_is_the_lost_share_of_the_stored_energy():
    k, da, db, eta = K_GRAIN, 4e-6, 1e-6, 0.9
    # the work of F_el - F = (1 - eta) F_el as the overlap shrinks from da to db
    lost = law.separation_dissipation(eta, law.stored_energy(k, da), law.stored_energy(k, db))
    assert lost == pytest.approx(_gauss(lambda s: (1 - eta) * k * s**1.5, db, da), rel=1e-12)
    assert law.band_relaxation_rate(eta, k, da, 1e-3, MASS) == pytest.approx(
        (1 - eta) * law.elastic_force(k, da) / (1e-3 * MASS), rel=1e-14)


def _collision(k, mu, u, eta, steps=50_000):
    """mu d'' = -eta k d^1.5 by classic RK4, eta = 1 while d grows, the peak and the
    end located by a last partial step: (time to peak, duration, exit speed,
    int (mu/2) d'^2 dt, int (2/5) k d^2.5 dt), the integrals by the trapezoid rule."""
    h = 1.2 * law.collision_duration(k, mu, u, eta) / steps

    def rk4(d, r, hh, e):
        def acc(dd):
            return -e * k * max(dd, 0.0) ** 1.5 / mu
        a1 = acc(d)
        a2 = acc(d + 0.5 * hh * r)
        a3 = acc(d + 0.5 * hh * (r + 0.5 * hh * a1))
        a4 = acc(d + hh * (r + 0.5 * hh * a2))
        return (d + hh * r + hh * hh / 6 * (a1 + a2 + a3),
                r + hh / 6 * (a1 + 2 * a2 + 2 * a3 + a4))

    def energies(d, r):
        return 0.5 * mu * r * r, 0.4 * k * max(d, 0.0) ** 2.5

    d, r, t, e, t_peak, ke, pe = 0.0, u, 0.0, 1.0, None, 0.0, 0.0
    while True:
        dn, rn = rk4(d, r, h, e)
        hh = h
        if e == 1.0 and rn < 0.0:
            hh = h * r / (r - rn)
        elif dn < 0.0:
            hh = h * d / (d - dn)
        if hh != h:
            dn, rn = rk4(d, r, hh, e)
        (ka, pa), (kb, pb) = energies(d, r), energies(dn, rn)
        ke += 0.5 * hh * (ka + kb)
        pe += 0.5 * hh * (pa + pb)
        d, r, t = dn, rn, t + hh
        if hh != h and e == 1.0:
            t_peak, e = t, eta
        elif hh != h:
            return t_peak, t, -r, ke, pe


@pytest.mark.parametrize("partner, k, mu", PARTNERS)
def test_closed_form_collision_against_a_fine_integration(partner, k, mu):
    """The closed-form pair's scales and energy integrals against one collision
    integrated numerically (measured agreement 1e-12)."""
    u, eta = 1.0, 0.9
    t_peak, duration, exit_speed, ke, pe = _collision(k, mu, u, eta)
    dmax = law.peak_overlap(k, mu, u)
    assert law.time_to_peak(dmax, u) == pytest.approx(t_peak, rel=1e-9)
    assert law.collision_duration(k, mu, u, eta) == pytest.approx(duration, rel=1e-9)
    assert exit_speed == pytest.approx(math.sqrt(eta) * u, rel=1e-9)
    ke_int, pe_int, e_rel = law.collision_integrals(mu, u, dmax, eta, math.sqrt(eta))
    assert e_rel == pytest.approx(0.5 * mu * u * u, rel=1e-15)
    assert ke_int == pytest.approx(ke, rel=1e-9)
    assert pe_int == pytest.approx(pe, rel=1e-9)
