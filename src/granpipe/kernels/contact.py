"""The contact law, Hertz with asymmetric dissipation, as small compiled functions.

Both integrators and the event integrator's closed-form pairs compute every
force, stored energy, stiffness, duration and peak overlap here, so that
another law (Hooke, a damping model) is a change of this module. Scalars in,
scalars out [SI]; the contact index convention is that of
:mod:`granpipe.kernels.layout` (c = 0 left wall, 1..N-1 grain pairs, N right wall).

For an overlap ``delta`` of a contact with stiffness ``k`` [N/m^1.5]:

================================  =========================================
elastic (loading-curve) force     F_el = k delta^1.5
force                             F = eta F_el, eta = 1 in compression,
                                  eta_sep in separation, the ramp between
stored elastic energy             (2/5) k delta^2.5
stiffness dF_el / d delta         (3/2) k delta^0.5
peak overlap at approach speed u  (5 mu u^2 / (4 k))^(2/5)
elastic duration                  2 I_t delta_max / u (2.9432 delta_max / u)
================================  =========================================

The square root of an overlap is the costly part of the law, so the event
integrator computes it once per contact and evaluation and the functions of
the overlap used there take it as ``root`` (the ``_at`` forms and the energy
integrals' derivatives); the others compute it. The stored energy also has a
form from the force just computed. :mod:`granpipe.physics` holds the
same closed forms in plain Python, as the theory the tests compare against
(tests/test_contact_law.py), and the Hertz integrals both use.
"""

import math

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels.layout import PHASE_BAND, PHASE_COMPRESSION, PHASE_SEPARATION
from granpipe.physics import HERTZ_DURATION_COEFF, HERTZ_ELASTIC_WEIGHT, HERTZ_TIME_TO_PEAK

# --- geometry of a contact -----------------------------------------------------


@njit(cache=True, **NO_REFCOUNT)
def overlap(c, n, x, v, radius, diameter, x_left, x_right, v_wall):
    """Overlap [m] and overlap rate [m/s] of contact c; walls at x_left, x_right [m]
    moving at v_wall [m/s]."""
    if c == 0:
        return x_left + radius - x[0], v_wall - v[0]
    if c == n:
        return x[n - 1] + radius - x_right, v[n - 1] - v_wall
    return diameter - (x[c] - x[c - 1]), v[c - 1] - v[c]


@njit(cache=True, **NO_REFCOUNT)
def closing_rate(c, n, u, u_wall):
    """The overlap rate of contact c from grain velocities u [m/s] and the walls' u_wall,
    or its derivative from accelerations [m/s^2]."""
    if c == 0:
        return u_wall - u[0]
    if c == n:
        return u[n - 1] - u_wall
    return u[c - 1] - u[c]


@njit(cache=True, inline="always")
def is_wall(c, n):
    return c == 0 or c == n


@njit(cache=True, inline="always")
def stiffness_of(c, n, k_grain, k_wall):
    """Hertz stiffness k [N/m^1.5] of contact c."""
    return k_wall if c == 0 or c == n else k_grain


@njit(cache=True, inline="always")
def reduced_mass_of(c, n, mass, mu_grain):
    """Reduced mass [kg] of contact c: the grain's against a wall, mu_grain between grains."""
    return mass if c == 0 or c == n else mu_grain


# --- the force law -----------------------------------------------------------------


@njit(cache=True, inline="always")
def elastic_force(k, delta):
    """F_el = k delta^1.5 [N] at overlap delta > 0 [m]."""
    return elastic_force_at(k, delta, math.sqrt(delta))


@njit(cache=True, inline="always")
def elastic_force_at(k, delta, root):
    """F_el [N] from the overlap [m] and its square root, computed once per evaluation."""
    return k * delta * root


@njit(cache=True, inline="always")
def stored_energy(k, delta):
    """(2/5) k delta^2.5 [J]: the elastic energy along the loading curve."""
    return 0.4 * k * delta * delta * math.sqrt(delta)


@njit(cache=True, inline="always")
def stored_energy_at(elastic_force_N, delta):
    """The same energy from F_el = k delta^1.5 already computed: (2/5) F_el delta [J]."""
    return 0.4 * elastic_force_N * delta


@njit(cache=True, inline="always")
def stiffness(k, root):
    """dF_el / d delta = (3/2) k delta^0.5 [N/m], from root = delta^0.5 [m^0.5]."""
    return 1.5 * k * root


@njit(cache=True, inline="always")
def ramp_eta(rate, eta_sep, half_width):
    """The ramp's eta at overlap rate [m/s]: (1 + eta)/2 + (1 - eta)/2 clip(rate / (w/2));
    at width 0 the sign of the rate (1, eta_sep, and their mean at rate 0)."""
    if half_width > 0.0:
        sw = min(max(rate / half_width, -1.0), 1.0)
    else:
        sw = 1.0 if rate > 0.0 else (-1.0 if rate < 0.0 else 0.0)
    return 0.5 * (1.0 + eta_sep) + 0.5 * (1.0 - eta_sep) * sw


@njit(cache=True, inline="always")
def eta(phase, rate, eta_sep, half_width):
    """eta of a contact in a phase at overlap rate [m/s]: 1 in compression, eta_sep in
    separation, the ramp in its band."""
    if phase == PHASE_SEPARATION:
        return eta_sep
    if phase == PHASE_BAND:
        return ramp_eta(rate, eta_sep, half_width)
    return 1.0


@njit(cache=True, inline="always")
def eta_and_slope(phase, rate, eta_sep, half_width):
    """eta of a contact in a phase at overlap rate [m/s], and d eta / d rate [s/m]
    (PHASE_BAND: the ramp, half_width > 0)."""
    if phase == PHASE_SEPARATION:
        return eta_sep, 0.0
    if phase == PHASE_BAND:
        slope = 0.5 * (1.0 - eta_sep) / half_width if abs(rate) < half_width else 0.0
        return ramp_eta(rate, eta_sep, half_width), slope
    return 1.0, 0.0


@njit(cache=True, inline="always")
def hysteresis_phase(phase, rate, reload_speed):
    """The hysteresis switch: compression turns into separation when the rate [m/s]
    falls below 0, and back once it exceeds reload_speed [m/s]."""
    if phase == PHASE_COMPRESSION and rate < 0.0:
        return PHASE_SEPARATION
    if phase == PHASE_SEPARATION and rate > reload_speed:
        return PHASE_COMPRESSION
    return phase


# --- derivatives for the energy integrals of a step -----------------------------------


@njit(cache=True, inline="always")
def force_and_rate(eta, eta_rate, k, delta, root, rate):
    """F = eta k delta^1.5 [N] and dF/dt [N/s] at overlap delta [m] (root its square
    root) and overlap rate [m/s], eta changing at eta_rate [1/s]."""
    elastic = elastic_force_at(k, delta, root)
    return eta * elastic, eta * stiffness(k, root) * rate + eta_rate * elastic


@njit(cache=True, inline="always")
def separation_dissipation(eta_sep, stored_from, stored_to):
    """Energy [J] dissipated while a separating overlap shrinks from stored elastic
    energy stored_from to stored_to [J]: (1 - eta_sep) times the drop, exactly."""
    return (1.0 - eta_sep) * (stored_from - stored_to)


@njit(cache=True, inline="always")
def band_dissipation_rate(eta, eta_rate, k, delta, root, rate, rate_rate):
    """Dissipation rate (F_el - F)(-rate) [W] inside the ramp's band and its time
    derivative [W/s] at overlap delta [m] (root its square root), rate_rate the
    overlap's acceleration [m/s^2]."""
    fe = elastic_force_at(k, delta, root)
    q = -(1.0 - eta) * fe * rate
    dq = eta_rate * fe * rate - (1.0 - eta) * stiffness(k, root) * rate * rate - (1.0 - eta) * fe * rate_rate
    return q, dq


@njit(cache=True, inline="always")
def band_relaxation_rate(eta_sep, k, delta, width, mu):
    """lambda = (1 - eta_sep) F_el / (mu w) [1/s]: how fast the rate relaxes inside
    the ramp's band of width w [m/s] (its slope there is (1 - eta_sep) / w)."""
    return (1.0 - eta_sep) * k * delta * math.sqrt(delta) / (width * mu)


# --- one collision in closed form -------------------------------------------------------


@njit(cache=True, inline="always")
def peak_overlap(k, mu, speed):
    """delta_max = (5 mu u^2 / (4 k))^(2/5) [m] at approach speed u [m/s]."""
    return (1.25 * mu * speed * speed / k) ** 0.4


@njit(cache=True, inline="always")
def time_to_peak(delta_max, speed):
    """Time [s] from contact to the peak overlap of an elastic collision."""
    return HERTZ_TIME_TO_PEAK * delta_max / speed


@njit(cache=True, inline="always")
def elastic_duration(k, mu, speed):
    """Elastic Hertz duration [s] at approach speed [m/s], 2.9432 delta_max / u; inf at
    zero speed."""
    if speed <= 0.0:
        return math.inf
    return HERTZ_DURATION_COEFF * peak_overlap(k, mu, speed) / speed


@njit(cache=True, inline="always")
def collision_duration(k, mu, speed, eta_sep):
    """Duration [s] with dissipation: the separation along eta_sep F_el takes
    eta_sep^(-1/2) times the compression's time."""
    return time_to_peak(peak_overlap(k, mu, speed), speed) * (1.0 + 1.0 / math.sqrt(eta_sep))


@njit(cache=True, inline="always")
def collision_integrals(mu, speed, delta_max, eta_sep, root_eta):
    """Time integrals over one closed-form collision, relative motion only:
    (kinetic energy [J s], stored energy [J s], the approach energy mu u^2 / 2 [J]).
    Compression takes t_c = I_t delta_max / u and stores, integrated,
    e I_e delta_max / u; separation is the same curve slowed by 1 / sqrt(eta_sep)
    with the kinetic energy eta_sep times the stored energy's drop."""
    t_comp = time_to_peak(delta_max, speed)
    e_rel = 0.5 * mu * speed * speed
    pe_comp = e_rel * delta_max / speed * HERTZ_ELASTIC_WEIGHT
    pe_sep = pe_comp / root_eta
    t_sep = t_comp / root_eta
    ke_rel = e_rel * t_comp - pe_comp + eta_sep * (e_rel * t_sep - pe_sep)
    return ke_rel, pe_comp + pe_sep, e_rel


@njit(cache=True)
def ramp_collision_coefficients(eta_sep):
    """(C, D) of an isolated collision under the ramp of width w at approach speed u.

    Kinetic-energy ratio eta_sep + C (w/u)^2 + O((w/u)^4) and duration
    tau_exact + D mu w / (2 F_max) + O((w/u)^2 tau), to leading order in w/u
    (derivation: the force is ~F_max across the band; see
    :class:`granpipe.scene.Contact`). C = (1 - eta)/4 + eta J / 2 with
    J = int_-1^1 s ds / (a + b s) = 2/b - (a/b^2) ln(1/eta), a = (1 + eta)/2,
    b = (1 - eta)/2; D = 2 ln(1/eta)/(1 - eta) - 1 - 1/eta. Checked against a
    DOP853 solution at rtol 1e-13 (eta = 0.9, w/u = 0.1 to 0.003): C to 2e-8,
    D to O(w/u), the duration residual -4.8e-4 (w/u)^2 tau.
    """
    eps = 1.0 - eta_sep
    if eps <= 0.0:
        return 0.0, 0.0
    a = 0.5 * (1.0 + eta_sep)
    b = 0.5 * eps
    if b < 1.0e-3:
        # series: the closed forms cancel catastrophically as eta -> 1
        q = b / a
        j = -(2.0 / 3.0) * q / a * (1.0 + 0.6 * q * q)
        big_d = -eps * eps / 3.0 * (1.0 + 1.5 * eps)
    else:
        j = 2.0 / b - a / (b * b) * math.log(1.0 / eta_sep)
        big_d = 2.0 * math.log(1.0 / eta_sep) / eps - 1.0 - 1.0 / eta_sep
    return 0.25 * eps + 0.5 * eta_sep * j, big_d


@njit(cache=True, inline="always")
def ramp_duration_shift(ramp_d, mu, width, k, delta_max):
    """The ramp's leading-order change of a collision's duration [s], D mu w / (2 F_max)."""
    return ramp_d * mu * width / (2.0 * k * delta_max * math.sqrt(delta_max))
