"""Event-driven integrator: exact free flight, closed-form pair contacts, RKN4 clusters.

Arrays only (layouts and dimension legend in :mod:`granpipe.kernels.layout`);
same signature, flags, recorders and status codes as
:func:`granpipe.kernels.verlet.run_verlet`. Continuous time lives in
``ks[KS_TIME]``; ``cnt[CN_STEP]`` counts numerical steps, ``cnt[CN_EVENTS]``
contact events (starts, switches, ends, closed-form contacts).

Three regimes, chosen at every event:

* Free flight (no contact open): every grain moves exactly (constant force
  g). Grain-grain contact times are closed-form; a grain-wall contact time is
  the first root of the gap against the sine wall, found by conservative
  advancement: the gap's second derivative is bounded by |g| + A omega^2, so
  the quadratic lower bound from the gap and its rate says how far time can
  safely jump without touching. No root can be skipped, grazing included.
* Closed-form pair: an isolated grain-grain contact. The pair's centre of mass
  flies freely; the overlap obeys mu delta'' = -eta k delta^1.5 and the pair
  leaves after tau = (delta_max / u) I_t (1 + eta^-1/2) at sqrt(eta) u. It is
  taken only when a conservative bound proves that no third body or wall can
  touch either grain before it ends, and when it ends inside the period before
  the next trajectory sample (so every period starts, and every sample is
  taken, with all grains at one time). Its energy integrals are analytic.
* Clusters: every other contact is integrated with the 4th-order
  Runge-Kutta-Nystrom scheme (3 force evaluations per step), all grains not in
  a closed-form pair stepped together (free ones exactly). The step is the
  contact's closed-form duration at its entry speed (or its local period, if
  shorter) over ``contact_steps``; near the start and end of an overlap, where
  delta^1.5 is singular, steps are graded as (time from the end)^(5/8) down
  to tau contact_steps^-1.6, which restores 4th order: geometric grading left
  the errors at O(h^2.5-3) (tests/test_event.py::test_collisions_match_closed_form,
  granpipe.accuracy.collision_ladder).
  Starts (overlap 0), compression -> separation switches (rate 0), ends and
  reloads are located on the cubic Hermite interpolant of each step and the
  step is retaken to the event, so eta changes exactly there.
* The ramp switch (contact.switch = "ramp", width w > 0): a contact is in
  compression (eta = 1) above the rate w/2, in separation (eta_sep) below
  -w/2, and in between in the band phase, where eta = eta(rate) is continuous;
  band entries (rate w/2 down, -w/2 up) and exits (BAND_MARGIN w beyond an
  edge) are located as events like the switch. A step with a contact in the
  band is classic RK4 on (x, v) (the force depends on the rate), limited by
  the band passage and the rate's relaxation constant (BAND_*). Closed-form
  pairs carry the ramp's leading-order corrections to the exit speed and the
  duration (:func:`ramp_collision_coefficients`) and are taken only when
  w / u <= 1 / contact_steps: there the energy ratio is exact to ~1e-10 and
  the duration to 5e-4 (w/u)^2 <= 5e-7 at 32 steps, within the integrated
  contacts' own error (their time integrals of kinetic and elastic energy
  keep the exact-law values, off by O(w/u) (1 - eta_sep)^2 of one contact's
  share). Slower pairs are integrated. Width 0 is the exact sign switch.

Array-taking helpers, here and in :mod:`granpipe.kernels.recorders`, are
compiled without reference counting (``_nrt=False``, see the note on
``recorders.NO_REFCOUNT``): numba's atomic increments and decrements of every
array argument cost more than the step's arithmetic (over half the run time).

Energy integrals over a numerical step use the trapezoid rule with the
endpoint-derivative correction (O(h^4)); dissipation is exact,
(1 - eta) * 0.4 k (delta_0^2.5 - delta_1^2.5) over a separation step, and
the same quadrature of (F_el - F)(-rate) over a band step (negative while the
band compresses, F < F_el at rate > 0; positive net over a band passage).
"""

import math

import numpy as np
from numba import njit

from granpipe.kernels import recorders as rec
from granpipe.kernels.recorders import NO_REFCOUNT
from granpipe.kernels.layout import (
    CN_EVENTS, CN_STATUS, CN_STEP, CS_ENTRY_SPEED, CS_MAX_OVERLAP, CS_PHASE, CS_START, KS_NEXT_SAMPLE,
    KS_TIME, NOT_FINITE, OK, ORDER_VIOLATED, OUTSIDE_TUBE, OVERLAP_TOO_LARGE, P_AMPLITUDE,
    P_CLOSED_FORM, P_CONTACT_STEPS, P_DROP_RATIO, P_END_TIME, P_ETA_SEP, P_FREQUENCY, P_GRAVITY,
    P_K_GRAIN, P_K_WALL, P_MASS, P_OMEGA, P_OVERLAP_LIMIT, P_RADIUS, P_RECORD_FROM,
    P_RELOAD_SPEED, P_SWITCH, P_SWITCH_WIDTH, P_TRAJ_INTERVAL, P_X_LEFT0, P_X_RIGHT0, PA_DISSIPATED, PA_DURATION,
    PA_ELASTIC_INT, PA_ENERGY_START, PA_KINETIC_INT, PA_WORK_LEFT, PA_WORK_RIGHT,
    PHASE_BAND, PHASE_COMPRESSION, PHASE_OPEN, PHASE_SEPARATION, SWITCH_RAMP,
)


def _beta(a, b):
    return math.gamma(a) * math.gamma(b) / math.gamma(a + b)


# Hertz integrals in units of delta_max / u: time to the peak overlap,
# int_0^1 dx / sqrt(1 - x^2.5), and the elastic-energy weight int_0^1 x^2.5 / sqrt(1 - x^2.5).
I_TIME = 0.4 * _beta(0.4, 0.5)
I_ELASTIC = 0.4 * _beta(1.4, 0.5)

# Gap below which a free-flight root counts as reached [in units of the radius]:
# a timing error of about 1e-12 R / v, far below every tolerance.
GAP_TOL = 1.0e-12
# Conservative advancement stops after this many jumps and simply lands there
# (then starts again): only an exactly tangential approach can need more.
MAX_JUMPS = 200
# The wall is interpolated by a cubic over a numerical step: bounding the step
# by T / STEPS_PER_PERIOD_MIN keeps that error below 1e-9 of the amplitude.
STEPS_PER_PERIOD_MIN = 1000.0

# Near an end of the overlap (time s from it) the force ~ s^1.5 has a fourth
# derivative ~ s^-2.5, so an RKN4 step h there errs by ~ h^5 s^-2.5. Steps
# h = h_nom (s / s_g)^(5/8) inside the zone s < s_g = GRADE_ZONE tau make that
# error uniform, O(h_nom^4) in all, where geometric grading leaves O(h_nom^2.5).
GRADE_ZONE = 0.1
GRADE_POWER = 0.625

# Ramp switch (contact.switch = "ramp", width w > 0): inside the band
# |rate| <= w/2 the force depends on the rate, so a step there is classic RK4
# on (x, v) instead of RKN4, limited to w / (BAND_STEPS |relative acceleration|)
# (the band passage resolved) and to BAND_STIFF / lambda, lambda = (1 - eta_sep)
# F_el / (mu w) the rate's relaxation constant inside the band (RK4 stays
# accurate where the rate slides inside the band). A contact leaves the band
# only once the rate is BAND_MARGIN w beyond its edge (eta there is already 1
# or eta_sep, so that costs nothing), which keeps a located exit from
# re-entering at once.
BAND_STEPS = 4.0
BAND_STIFF = 0.5
BAND_MARGIN = 0.01

EV_NONE = 0
EV_START = 1
EV_SWITCH = 2
EV_END = 3
EV_RELOAD = 4


@njit(cache=True)
def run_event(dissipation, wall_motion, gravity, rec_energy, rec_impacts, rec_episodes,
              rec_trajectory, params, x, v, a, cs, ks, per, period_from, period_to,
              episodes, ps, peaks, windows, traj, cnt, ft):
    """Advance periods [period_from, period_to); see :func:`_event_periods`.

    The flags are runtime arguments here, not ``literally`` as in the reference
    kernel: numba resolves a literal dispatch in Python on every call (about
    15 ms), which would dominate a whole 1000-period event run in 100 chunks,
    while the untaken branches cost under a few per cent of a step.
    """
    return _event_periods(dissipation, wall_motion, gravity, rec_energy, rec_impacts, rec_episodes,
                          rec_trajectory, params, x, v, a, cs, ks, per, period_from, period_to,
                          episodes, ps, peaks, windows, traj, cnt, ft)


@njit(cache=True, **NO_REFCOUNT)
def _overlap(c, n, x, v, radius, diameter, xl, xr, vw):
    """Overlap [m] and overlap rate [m/s] of contact c."""
    if c == 0:
        return xl + radius - x[0], vw - v[0]
    if c == n:
        return x[n - 1] + radius - xr, v[n - 1] - vw
    return diameter - (x[c] - x[c - 1]), v[c - 1] - v[c]


@njit(cache=True, inline="always")
def _elastic_duration(k, mu, speed):
    """Elastic Hertz duration [s] at approach speed [m/s]; inf at zero speed."""
    if speed <= 0.0:
        return math.inf
    return 2.0 * I_TIME * (1.25 * mu * speed * speed / k) ** 0.4 / speed


@njit(cache=True, inline="always")
def _wall_offset(t, amp, om, wall_motion):
    """Wall displacement [m], velocity [m/s], acceleration [m/s^2] at t."""
    if wall_motion:
        s = math.sin(om * t)
        c = math.cos(om * t)
        return amp * s, amp * om * c, -amp * om * om * s
    return 0.0, 0.0, 0.0


@njit(cache=True, **NO_REFCOUNT)
def _accelerations(x, vel, off, vw, cs, force, acc, m, radius, diameter, k_grain, k_wall, eta_eff,
                   half_w, x_left0, x_right0, g):
    """Contact forces [N] of the non-open contacts and grain accelerations [m/s^2];
    off, vw are the walls' displacement [m] and velocity [m/s] at the time of x, vel;
    the velocities matter only in PHASE_BAND contacts (eta of the overlap rate)."""
    n = x.shape[0]
    f_left = 0.0
    for c in range(n + 1):
        f = 0.0
        phase = cs[c, CS_PHASE]
        if phase != PHASE_OPEN:
            if c == 0:
                d = x_left0 + off + radius - x[0]
                k = k_wall
            elif c == n:
                d = x[n - 1] + radius - x_right0 - off
                k = k_wall
            else:
                d = diameter - (x[c] - x[c - 1])
                k = k_grain
            if d > 0.0:
                f = k * d * math.sqrt(d)
                if phase == PHASE_SEPARATION:
                    f *= eta_eff
                elif phase == PHASE_BAND:
                    if c == 0:
                        r = vw - vel[0]
                    elif c == n:
                        r = vel[n - 1] - vw
                    else:
                        r = vel[c - 1] - vel[c]
                    f *= _ramp_eta(r, eta_eff, half_w)
        force[c] = f
        # from the force just computed, not reloaded from force[]: a vectorised reload
        # of the scalar stores stalls on store forwarding
        if c > 0:
            acc[c - 1] = (f_left - f) / m + g
        f_left = f


@njit(cache=True, inline="always")
def _ramp_eta(rate, eta_eff, half_w):
    """The ramp's eta at overlap rate [m/s]: (1 + eta)/2 + (1 - eta)/2 clip(rate / (w/2))."""
    sw = min(max(rate / half_w, -1.0), 1.0)
    return 0.5 * (1.0 + eta_eff) + 0.5 * (1.0 - eta_eff) * sw


@njit(cache=True, inline="always")
def _eta_and_slope(phase, rate, eta_eff, half_w):
    """eta of a contact in a phase at overlap rate [m/s], and d eta / d rate [s/m]."""
    if phase == PHASE_SEPARATION:
        return eta_eff, 0.0
    if phase == PHASE_BAND:
        slope = 0.5 * (1.0 - eta_eff) / half_w if abs(rate) < half_w else 0.0
        return _ramp_eta(rate, eta_eff, half_w), slope
    return 1.0, 0.0


@njit(cache=True, **NO_REFCOUNT)
def _relative_acceleration(c, n, acc, aw):
    """d(overlap rate)/dt [m/s^2] of contact c from grain and wall accelerations."""
    if c == 0:
        return aw - acc[0]
    if c == n:
        return acc[n - 1] - aw
    return acc[c - 1] - acc[c]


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
def _cubic(b0, b1, b2, b3, th):
    return ((b3 * th + b2) * th + b1) * th + b0


@njit(cache=True)
def _first_crossing(b0, b1, b2, b3, upward):
    """First th in [0, 1] where b0 + b1 th + b2 th^2 + b3 th^3 crosses zero upwards
    (from <= 0 to > 0) or downwards (from > 0 to <= 0); 2.0 if it does not.

    The cubic is split at its extrema into monotonic pieces, so a double
    crossing inside the interval (a grazing contact) is found too.
    """
    r1 = 2.0
    r2 = 2.0
    qa = 3.0 * b3
    qb = 2.0 * b2
    if qa == 0.0:
        if qb != 0.0:
            r1 = -b1 / qb
    else:
        disc = qb * qb - 4.0 * qa * b1
        if disc >= 0.0:
            q = -0.5 * (qb + math.copysign(math.sqrt(disc), qb))
            r1 = q / qa
            if q != 0.0:
                r2 = b1 / q
    if r2 < r1:
        r1, r2 = r2, r1
    lo = 0.0
    p_lo = b0
    for piece in range(3):
        if piece == 0:
            hi = r1
        elif piece == 1:
            hi = r2
        else:
            hi = 1.0
        if not (lo < hi <= 1.0):
            if piece < 2:
                continue
            hi = 1.0
        p_hi = _cubic(b0, b1, b2, b3, hi)
        if (upward and p_lo <= 0.0 < p_hi) or ((not upward) and p_lo > 0.0 >= p_hi):
            # Newton inside the shrinking bracket, bisecting when it would leave it
            a_ = lo
            b_ = hi
            th = 0.5 * (a_ + b_)
            for _ in range(64):
                pm = _cubic(b0, b1, b2, b3, th)
                if (pm > 0.0) == upward:
                    b_ = th
                else:
                    a_ = th
                slope = (3.0 * b3 * th + 2.0 * b2) * th + b1
                nxt = th - pm / slope if slope != 0.0 else 0.5 * (a_ + b_)
                if not a_ < nxt < b_:
                    nxt = 0.5 * (a_ + b_)
                if b_ - a_ <= 1e-15:
                    return b_
                if abs(nxt - th) <= 1e-15:
                    return nxt
                th = nxt
            return b_
        lo = hi
        p_lo = p_hi
        if lo >= 1.0:
            break
    return 2.0


@njit(cache=True)
def _wall_contact_time(side, xi, vi, t, horizon, g, radius, x_wall0, amp, om, wall_motion):
    """First time in [t, horizon] at which a freely flying grain touches a wall.

    Returns (time [s], touches): touches is False when the horizon (or, for an
    exactly tangential approach, the jump limit) is reached first. The gap G
    has |G''| <= |g| + A omega^2, so G(s0 + u) >= G + G' u - c u^2 / 2: jumping
    to the first root of that bound can never pass a root of G.
    """
    curv = abs(g) + amp * om * om
    jerk = amp * om * om * om
    tol = GAP_TOL * radius
    s = 0.0
    for _ in range(MAX_JUMPS):
        off, vw, aw = _wall_offset(t + s, amp, om, wall_motion)
        xg = xi + vi * s + 0.5 * g * s * s
        vg = vi + g * s
        if side == 0:
            gap = xg - radius - x_wall0 - off
            rate = vg - vw
        else:
            gap = x_wall0 + off - xg - radius
            rate = vw - vg
        if gap <= tol:
            if rate < 0.0:
                return t + s, True
            if rate == 0.0:
                # touching at rest: the relative acceleration decides; if it pulls apart,
                # the gap grows as acc s^2 / 2 - jerk s^3 / 6 for s < 3 acc / jerk
                acc = g - aw if side == 0 else aw - g
                if acc < 0.0:
                    return t + s, True
                if jerk == 0.0:
                    return horizon, False
                # acc == 0 exactly (measure zero): step past it by a negligible time
                s += max(1.5 * acc / jerk, GAP_TOL / om)
                if t + s >= horizon:
                    return horizon, False
                continue
            # leaving a contact that just ended: the bound from zero gap is safe
            gap = 0.0
        if curv == 0.0:
            if rate >= 0.0:
                return horizon, False
            ds = gap / -rate
        else:
            disc = math.sqrt(rate * rate + 2.0 * curv * gap)
            if rate < 0.0:
                ds = 2.0 * gap / (disc - rate)
            else:
                ds = (rate + disc) / curv
        if ds <= 0.0:
            return t + s, True
        s += ds
        if t + s >= horizon:
            return horizon, False
    return t + s, False


@njit(cache=True)
def _event_periods(dissipation, wall_motion, gravity, rec_energy, rec_impacts, rec_episodes,
                   rec_trajectory, params, x, v, a, cs, ks, per, period_from, period_to,
                   episodes, ps, peaks, windows, traj, cnt, ft):
    """Event-driven integration over whole periods.

    x, v, a: float64[N] positions [m], velocities [m/s], accelerations [m/s^2]
    at time ks[KS_TIME]; cs: float64[C, NCS] with the phase of each contact.
    Returns the status code (layout.OK or a fault, with details in cnt and ft).
    """
    n = x.shape[0]
    m = params[P_MASS]
    radius = params[P_RADIUS]
    diameter = 2.0 * radius
    k_grain = params[P_K_GRAIN]
    k_wall = params[P_K_WALL]
    eta_eff = params[P_ETA_SEP] if dissipation else 1.0
    root_eta = math.sqrt(eta_eff)
    ramp = params[P_SWITCH] == SWITCH_RAMP
    # the ramp's band [m/s]; without dissipation eta is 1 everywhere and there is none
    width = params[P_SWITCH_WIDTH] if (dissipation and ramp) else 0.0
    band = width > 0.0
    half_w = 0.5 * width
    band_exit = half_w + BAND_MARGIN * width
    # compression ends where the rate falls to comp_exit: the band's upper edge, or 0
    comp_exit = half_w
    # separation turns back into the band at its lower edge (ramp), or into compression
    # once the rate exceeds the reload speed (hysteresis, and the ramp at width 0: an
    # isolated collision never turns back, so it is the exact sign switch there, and the
    # guard keeps a contact whose rate the neighbours hold at 0 from an endless
    # sequence of ever shorter switches, which the exact law would ask for)
    reload = -half_w if band else params[P_RELOAD_SPEED]
    # closed-form pairs under the ramp: leading-order corrections (ramp_collision_coefficients),
    # taken only when w / u <= 1 / contact_steps (see the module docstring)
    ramp_c, ramp_d = ramp_collision_coefficients(eta_eff) if band else (0.0, 0.0)
    amp = params[P_AMPLITUDE] if wall_motion else 0.0
    om = params[P_OMEGA]
    x_left0 = params[P_X_LEFT0]
    x_right0 = params[P_X_RIGHT0]
    g = params[P_GRAVITY] if gravity else 0.0
    overlap_limit = params[P_OVERLAP_LIMIT]
    period = 1.0 / params[P_FREQUENCY]
    drop = params[P_DROP_RATIO]
    interval = params[P_TRAJ_INTERVAL]
    record_from = params[P_RECORD_FROM]
    t_stop = params[P_END_TIME]
    steps = params[P_CONTACT_STEPS]
    closed_form = params[P_CLOSED_FORM] > 0.0
    h_cap = period / STEPS_PER_PERIOD_MIN
    min_fraction = steps ** -0.6         # shortest step near a singular end, in units of h
    amax = amp * om * om
    v0 = amp * om
    mu_grain = 0.5 * m
    mass_pair = 2.0 * m

    # closed-form pairs, by contact: end time (inf: none), start, centre of mass, entry speed
    cf_end = cs[:, 0].copy()
    cf_end[:] = math.inf
    cf_start = cf_end.copy()
    cf_xcm = cf_end.copy()
    cf_vcm = cf_end.copy()
    cf_speed = cf_end.copy()
    cf_ratio = cf_end.copy()            # kinetic-energy ratio of the pair's collision
    entry_scale = np.full(n + 1, -1.0)  # elastic duration at each contact's entry speed [s]
    cf_grain = np.full(n, -1, np.int64)  # contact of a grain's closed-form pair, or -1
    force = cs[:, 0].copy()
    force_end = cs[:, 0].copy()
    d0 = cs[:, 0].copy()
    r0 = cs[:, 0].copy()
    d1 = cs[:, 0].copy()
    r1 = cs[:, 0].copy()
    x0 = x.copy()
    v_start = x.copy()
    k1 = x.copy()
    k2 = x.copy()
    k3 = x.copy()
    xs = x.copy()
    x1 = x.copy()
    v1 = x.copy()
    acc_end = x.copy()
    vs = x.copy()                       # RK4 (band steps): stage velocities and accelerations
    v2 = x.copy()
    v3 = x.copy()
    k4 = x.copy()

    t = ks[KS_TIME]
    # the walls at t, kept up to date: one sine per step where no wall is in contact
    w_off, w_vel, w_acc = _wall_offset(t, amp, om, wall_motion)
    _accelerations(x, v, w_off, w_vel, cs, force, k1, m, radius, diameter, k_grain, k_wall, eta_eff,
                   half_w, x_left0, x_right0, g)

    for p in range(period_from, period_to):
        t_period_end = min((p + 1) * period, t_stop)
        if rec_energy:
            kinetic = 0.0
            for i in range(n):
                kinetic += v[i] * v[i]
            elastic = 0.0
            for c in range(n + 1):
                if cs[c, CS_PHASE] != PHASE_OPEN:
                    dl, _ = _overlap(c, n, x, v, radius, diameter, x_left0 + w_off, x_right0 + w_off,
                                     w_vel)
                    if dl > 0.0:
                        elastic += 0.4 * (k_wall if c == 0 or c == n else k_grain) * dl * dl * math.sqrt(dl)
            per[p, PA_ENERGY_START] = 0.5 * m * kinetic + elastic
        while t < t_period_end:
            recording = t >= record_from
            horizon = t_period_end
            if rec_trajectory and ks[KS_NEXT_SAMPLE] < horizon:
                # samples wait for the recording to start, as in the reference kernel
                horizon = max(ks[KS_NEXT_SAMPLE], record_from, t)
            cf_horizon = horizon
            for c in range(1, n):
                if cf_end[c] < horizon:
                    horizon = cf_end[c]
            n_open = 0
            for c in range(n + 1):
                if cs[c, CS_PHASE] != PHASE_OPEN:
                    n_open += 1
            event_c = -1
            event_kind = EV_NONE
            event_target = PHASE_OPEN
            t_new = horizon
            if n_open == 0:
                # ---- free flight to the next contact, exactly ----
                for c in range(1, n):
                    if cf_grain[c - 1] >= 0 or cf_grain[c] >= 0:
                        continue
                    closing = v[c - 1] - v[c]
                    if closing > 0.0:
                        gap = x[c] - x[c - 1] - diameter
                        tc = t + max(gap, 0.0) / closing
                        if tc < t_new:
                            t_new = tc
                            event_c = c
                for side in range(2):
                    i = 0 if side == 0 else n - 1
                    if cf_grain[i] >= 0:
                        continue
                    tw, touches = _wall_contact_time(side, x[i], v[i], t, t_new, g, radius,
                                                     x_left0 if side == 0 else x_right0,
                                                     amp, om, wall_motion)
                    if tw < t_new:
                        t_new = tw
                        event_c = (0 if side == 0 else n) if touches else -1
                    elif touches and tw == t_new:
                        event_c = 0 if side == 0 else n
                if event_c >= 0:
                    event_kind = EV_START
                dt = t_new - t
                if rec_energy:
                    ke_int = 0.0
                    for i in range(n):
                        if cf_grain[i] < 0:
                            ke_int += v[i] * v[i] * dt + v[i] * g * dt * dt + g * g * dt * dt * dt / 3.0
                    per[p, PA_KINETIC_INT] += 0.5 * m * ke_int
                    per[p, PA_DURATION] += dt
                for i in range(n):
                    if cf_grain[i] < 0:
                        x[i] += v[i] * dt + 0.5 * g * dt * dt
                        v[i] += g * dt
                        k1[i] = g
                w_off, w_vel, w_acc = _wall_offset(t_new, amp, om, wall_motion)
            else:
                # ---- one RKN4 step of every grain outside closed-form pairs ----
                off = w_off
                vw = w_vel
                aw = w_acc
                walls_active = cs[0, CS_PHASE] != PHASE_OPEN or cs[n, CS_PHASE] != PHASE_OPEN
                any_band = False
                h = h_cap
                for c in range(n + 1):
                    dl, rt = _overlap(c, n, x, v, radius, diameter, x_left0 + off, x_right0 + off, vw)
                    d0[c] = dl
                    r0[c] = rt
                    if cs[c, CS_PHASE] == PHASE_OPEN:
                        continue
                    kc = k_wall if c == 0 or c == n else k_grain
                    muc = m if c == 0 or c == n else mu_grain
                    speed = abs(rt)
                    if speed <= cs[c, CS_ENTRY_SPEED]:
                        # the closed-form duration at the entry speed, computed once per episode
                        speed = cs[c, CS_ENTRY_SPEED]
                        if entry_scale[c] < 0.0:
                            entry_scale[c] = _elastic_duration(kc, muc, speed)
                        scale = entry_scale[c]
                    else:
                        scale = _elastic_duration(kc, muc, speed)
                    dpos = max(dl, 0.0)
                    if dpos > 0.0:
                        # four inverse local angular frequencies: the elastic duration at delta_max
                        scale = min(scale, 4.0 / math.sqrt(1.5 * kc * math.sqrt(dpos) / muc))
                    hc = scale / steps
                    if rt != 0.0:
                        # graded steps at the singular ends of the overlap (see GRADE_*)
                        to_zero = dpos / abs(rt)
                        if to_zero < GRADE_ZONE * scale:
                            hc *= max(min_fraction, (to_zero / (GRADE_ZONE * scale)) ** GRADE_POWER)
                    if cs[c, CS_PHASE] == PHASE_BAND:
                        # resolve the band passage and the rate's relaxation inside it (BAND_*)
                        any_band = True
                        racc = abs(_relative_acceleration(c, n, k1, aw))
                        if racc > 0.0:
                            hc = min(hc, width / (BAND_STEPS * racc))
                        lam = (1.0 - eta_eff) * kc * dpos * math.sqrt(dpos) / (width * muc)
                        if lam > 0.0:
                            hc = min(hc, BAND_STIFF / lam)
                    h = min(h, hc)
                if t + h < horizon:
                    t_new = t + h
                h = t_new - t
                for i in range(n):
                    x0[i] = x[i]
                    v_start[i] = v[i]
                for attempt in range(2):
                    if any_band:
                        # classic RK4 on (x, v): the force depends on the rate in the band
                        off_half, vw_half, _ = _wall_offset(t + 0.5 * h, amp, om, wall_motion)
                        for i in range(n):
                            if cf_grain[i] < 0:
                                xs[i] = x0[i] + 0.5 * h * v_start[i]
                                vs[i] = v_start[i] + 0.5 * h * k1[i]
                            else:
                                xs[i] = x0[i]
                                vs[i] = v_start[i]
                        _accelerations(xs, vs, off_half, vw_half, cs, force_end, k2, m, radius,
                                       diameter, k_grain, k_wall, eta_eff, half_w, x_left0, x_right0, g)
                        for i in range(n):
                            v2[i] = vs[i]
                            if cf_grain[i] < 0:
                                xs[i] = x0[i] + 0.5 * h * v2[i]
                                vs[i] = v_start[i] + 0.5 * h * k2[i]
                        _accelerations(xs, vs, off_half, vw_half, cs, force_end, k3, m, radius,
                                       diameter, k_grain, k_wall, eta_eff, half_w, x_left0, x_right0, g)
                        off1, vw1, aw1 = _wall_offset(t_new, amp, om, wall_motion)
                        for i in range(n):
                            v3[i] = vs[i]
                            if cf_grain[i] < 0:
                                xs[i] = x0[i] + h * v3[i]
                                vs[i] = v_start[i] + h * k3[i]
                        _accelerations(xs, vs, off1, vw1, cs, force_end, k4, m, radius,
                                       diameter, k_grain, k_wall, eta_eff, half_w, x_left0, x_right0, g)
                        for i in range(n):
                            if cf_grain[i] < 0:
                                x1[i] = x0[i] + h / 6.0 * (v_start[i] + 2.0 * v2[i] + 2.0 * v3[i] + vs[i])
                                v1[i] = v_start[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                            else:
                                x1[i] = x0[i]
                                v1[i] = v_start[i]
                    else:
                        for i in range(n):
                            if cf_grain[i] < 0:
                                xs[i] = x0[i] + 0.5 * h * v_start[i] + 0.125 * h * h * k1[i]
                            else:
                                xs[i] = x0[i]
                        off_half = 0.0
                        if walls_active:
                            off_half, _, _ = _wall_offset(t + 0.5 * h, amp, om, wall_motion)
                        _accelerations(xs, v_start, off_half, 0.0, cs, force_end, k2, m, radius,
                                       diameter, k_grain, k_wall, eta_eff, half_w, x_left0, x_right0, g)
                        off1, vw1, aw1 = _wall_offset(t_new, amp, om, wall_motion)
                        for i in range(n):
                            if cf_grain[i] < 0:
                                xs[i] = x0[i] + h * v_start[i] + 0.5 * h * h * k2[i]
                        _accelerations(xs, v_start, off1, vw1, cs, force_end, k3, m, radius,
                                       diameter, k_grain, k_wall, eta_eff, half_w, x_left0, x_right0, g)
                        for i in range(n):
                            if cf_grain[i] < 0:
                                x1[i] = x0[i] + h * v_start[i] + h * h / 6.0 * (k1[i] + 2.0 * k2[i])
                                v1[i] = v_start[i] + h / 6.0 * (k1[i] + 4.0 * k2[i] + k3[i])
                            else:
                                x1[i] = x0[i]
                                v1[i] = v_start[i]
                    cnt[CN_STEP] += 1
                    best = 2.0
                    best_c = -1
                    best_kind = EV_NONE
                    best_target = PHASE_OPEN
                    for c in range(n + 1):
                        dl, rt = _overlap(c, n, x1, v1, radius, diameter, x_left0 + off1,
                                          x_right0 + off1, vw1)
                        d1[c] = dl
                        r1[c] = rt
                        if attempt == 1:
                            continue
                        if c > 0 and cf_grain[c - 1] >= 0:
                            continue
                        if c < n and cf_grain[c] >= 0:
                            continue
                        # Hermite cubic of the overlap over the step, th in [0, 1]
                        b0 = d0[c]
                        b1 = h * r0[c]
                        b2 = -3.0 * d0[c] - 2.0 * h * r0[c] + 3.0 * dl - h * rt
                        b3 = 2.0 * d0[c] + h * r0[c] - 2.0 * dl + h * rt
                        phase = cs[c, CS_PHASE]
                        th = 2.0
                        kind = EV_NONE
                        target = PHASE_OPEN
                        if phase == PHASE_OPEN:
                            if dl > 0.0 or (r0[c] > 0.0 and rt < 0.0):
                                th = _first_crossing(b0, b1, b2, b3, True)
                                if th > 1.0 and dl > 0.0:
                                    th = 0.0
                                kind = EV_START
                        elif phase == PHASE_COMPRESSION:
                            # rate * h is the cubic's derivative: the rate crosses comp_exit
                            # where b1 - h comp_exit + 2 b2 th + 3 b3 th^2 does
                            if r0[c] <= comp_exit:
                                th = 0.0
                            elif rt < comp_exit or b3 > 0.0:
                                th = _first_crossing(b1 - h * comp_exit, 2.0 * b2, 3.0 * b3, 0.0, False)
                            kind = EV_SWITCH
                            target = PHASE_BAND if band else PHASE_SEPARATION
                        elif d0[c] <= 0.0 and (phase == PHASE_SEPARATION or r0[c] <= 0.0):
                            # (a band contact that has just started at overlap 0 is growing)
                            th = 0.0
                            kind = EV_END
                        else:
                            if dl <= 0.0 or (r0[c] < 0.0 and rt > 0.0):
                                th = _first_crossing(b0, b1, b2, b3, False)
                                kind = EV_END
                            if phase == PHASE_BAND:
                                # leave the band once the rate is BAND_MARGIN w beyond an edge
                                th_r = 2.0
                                if r0[c] > band_exit:
                                    th_r = 0.0
                                elif rt > band_exit or b3 < 0.0:
                                    th_r = _first_crossing(b1 - h * band_exit, 2.0 * b2, 3.0 * b3, 0.0,
                                                           True)
                                if th_r < th:
                                    th = th_r
                                    kind = EV_RELOAD
                                    target = PHASE_COMPRESSION
                                th_r = 2.0
                                if r0[c] < -band_exit:
                                    th_r = 0.0
                                elif rt < -band_exit or b3 > 0.0:
                                    th_r = _first_crossing(b1 + h * band_exit, 2.0 * b2, 3.0 * b3, 0.0,
                                                           False)
                                if th_r < th:
                                    th = th_r
                                    kind = EV_SWITCH
                                    target = PHASE_SEPARATION
                            elif dissipation:
                                th_r = 2.0
                                if band and r0[c] >= reload:
                                    th_r = 0.0
                                elif rt > reload or b3 < 0.0:
                                    th_r = _first_crossing(b1 - h * reload, 2.0 * b2, 3.0 * b3, 0.0,
                                                           True)
                                if th_r < th:
                                    th = th_r
                                    kind = EV_RELOAD
                                    target = PHASE_BAND if band else PHASE_COMPRESSION
                        if th < best:
                            best = th
                            best_c = c
                            best_kind = kind
                            best_target = target
                    if best <= 1.0 and attempt == 0:
                        event_c = best_c
                        event_kind = best_kind
                        event_target = best_target
                        t_new = t + best * h
                        h = t_new - t
                        continue
                    break
                # energy integrals and recorders with the phases of the step
                _accelerations(x1, v1, off1, vw1, cs, force_end, acc_end, m, radius, diameter, k_grain,
                               k_wall, eta_eff, half_w, x_left0, x_right0, g)
                for c in range(n + 1):
                    if cs[c, CS_PHASE] == PHASE_OPEN:
                        continue
                    dl = d1[c]
                    if dl > overlap_limit:
                        if dl > diameter:
                            rec.fail(cnt, ft, ORDER_VIOLATED, c, t_new, dl)
                        elif c == 0 or c == n:
                            rec.fail(cnt, ft, OUTSIDE_TUBE, c, t_new, dl)
                        else:
                            rec.fail(cnt, ft, OVERLAP_TOO_LARGE, c, t_new, dl)
                        ks[KS_TIME] = t_new
                        return cnt[CN_STATUS]
                if rec_energy:
                    ke_0 = 0.0
                    ke_1 = 0.0
                    dke_0 = 0.0
                    dke_1 = 0.0
                    for i in range(n):
                        if cf_grain[i] < 0:
                            ke_0 += v_start[i] * v_start[i]
                            ke_1 += v1[i] * v1[i]
                            dke_0 += v_start[i] * k1[i]
                            dke_1 += v1[i] * acc_end[i]
                    pe_0 = 0.0
                    pe_1 = 0.0
                    dpe_0 = 0.0
                    dpe_1 = 0.0
                    diss = 0.0
                    work_left = 0.0
                    work_right = 0.0
                    for c in range(n + 1):
                        phase = cs[c, CS_PHASE]
                        if phase == PHASE_OPEN:
                            continue
                        kc = k_wall if c == 0 or c == n else k_grain
                        da = max(d0[c], 0.0)
                        db = max(d1[c], 0.0)
                        sa = math.sqrt(da)
                        sb = math.sqrt(db)
                        pe_0 += 0.4 * kc * da * da * sa
                        pe_1 += 0.4 * kc * db * db * sb
                        dpe_0 += kc * da * sa * r0[c]
                        dpe_1 += kc * db * sb * r1[c]
                        eta_a, slope_a = _eta_and_slope(phase, r0[c], eta_eff, half_w)
                        eta_b, slope_b = _eta_and_slope(phase, r1[c], eta_eff, half_w)
                        # d eta / dt at both ends (nonzero only inside the ramp's band)
                        deta_a = 0.0
                        deta_b = 0.0
                        if phase == PHASE_SEPARATION:
                            diss += (1.0 - eta_eff) * 0.4 * kc * (da * da * sa - db * db * sb)
                        elif phase == PHASE_BAND:
                            # (F_el - F)(-rate) by the trapezoid with endpoint derivatives, O(h^5);
                            # negative where the band compresses (F < F_el at rate > 0)
                            deta_a = slope_a * _relative_acceleration(c, n, k1, aw)
                            deta_b = slope_b * _relative_acceleration(c, n, acc_end, aw1)
                            fe_a = kc * da * sa
                            fe_b = kc * db * sb
                            q_a = -(1.0 - eta_a) * fe_a * r0[c]
                            q_b = -(1.0 - eta_b) * fe_b * r1[c]
                            dq_a = (deta_a * fe_a * r0[c] - (1.0 - eta_a) * 1.5 * kc * sa * r0[c] * r0[c]
                                    - (1.0 - eta_a) * fe_a * _relative_acceleration(c, n, k1, aw))
                            dq_b = (deta_b * fe_b * r1[c] - (1.0 - eta_b) * 1.5 * kc * sb * r1[c] * r1[c]
                                    - (1.0 - eta_b) * fe_b * _relative_acceleration(c, n, acc_end, aw1))
                            diss += 0.5 * h * (q_a + q_b) + h * h / 12.0 * (dq_a - dq_b)
                        if c == 0 or c == n:
                            # wall power F v_w and its derivative, at both ends
                            f_a = eta_a * kc * da * sa
                            f_b = eta_b * kc * db * sb
                            df_a = eta_a * 1.5 * kc * sa * r0[c] + deta_a * kc * da * sa
                            df_b = eta_b * 1.5 * kc * sb * r1[c] + deta_b * kc * db * sb
                            p_a = f_a * vw
                            p_b = f_b * vw1
                            dp_a = df_a * vw + f_a * aw
                            dp_b = df_b * vw1 + f_b * aw1
                            work = 0.5 * h * (p_a + p_b) + h * h / 12.0 * (dp_a - dp_b)
                            if c == 0:
                                work_left += work
                            else:
                                work_right -= work
                    per[p, PA_KINETIC_INT] += 0.5 * m * (0.5 * h * (ke_0 + ke_1)
                                                         + h * h / 6.0 * (dke_0 - dke_1))
                    per[p, PA_ELASTIC_INT] += 0.5 * h * (pe_0 + pe_1) + h * h / 12.0 * (dpe_0 - dpe_1)
                    per[p, PA_WORK_LEFT] += work_left
                    per[p, PA_WORK_RIGHT] += work_right
                    per[p, PA_DISSIPATED] += diss
                    per[p, PA_DURATION] += h
                if rec_episodes:
                    for c in range(n + 1):
                        if cs[c, CS_PHASE] != PHASE_OPEN:
                            rec.follow_episode(cs, c, t_new, force_end[c], d1[c])
                if rec_impacts:
                    rec.follow_wall_force(ps, 0, t_new, force_end[0], drop, recording, peaks, cnt, ft)
                    rec.follow_wall_force(ps, 1, t_new, force_end[n], drop, recording, peaks, cnt, ft)
                for i in range(n):
                    x[i] = x1[i]
                    v[i] = v1[i]
                    k1[i] = acc_end[i]
                for c in range(n + 1):
                    force[c] = force_end[c]
                w_off = off1
                w_vel = vw1
                w_acc = aw1
            t = t_new
            # ---- events at t ----
            if event_kind != EV_NONE:
                cnt[CN_EVENTS] += 1
                c = event_c
                dl, rt = _overlap(c, n, x, v, radius, diameter, x_left0 + w_off, x_right0 + w_off, w_vel)
                if event_kind == EV_START:
                    tau = -1.0
                    # under the ramp, only pairs fast enough for the leading-order corrections
                    if closed_form and 0 < c < n and rt > 0.0 and width * steps <= rt:
                        tau = _pair_window(c, t, x, v, cs, cf_grain, rt, m, radius, diameter, k_grain,
                                           k_wall, eta_eff, amp, om, x_left0, x_right0, g, amax, v0,
                                           overlap_limit, cf_horizon, wall_motion)
                    if tau > 0.0:
                        cf_ratio[c] = eta_eff
                        if band:
                            # the ramp's leading-order corrections (ramp_collision_coefficients):
                            # duration (shorter: D < 0, so the window proven above still holds)
                            # and energy ratio
                            dmax = (1.25 * mu_grain * rt * rt / k_grain) ** 0.4
                            tau += ramp_d * mu_grain * width / (2.0 * k_grain * dmax * math.sqrt(dmax))
                            cf_ratio[c] += ramp_c * (width / rt) ** 2
                        cf_end[c] = t + tau
                        cf_start[c] = t
                        cf_xcm[c] = 0.5 * (x[c - 1] + x[c])
                        cf_vcm[c] = 0.5 * (v[c - 1] + v[c])
                        cf_speed[c] = rt
                        cf_grain[c - 1] = c
                        cf_grain[c] = c
                    else:
                        # a slow start (grazing, touching) begins inside the ramp's band
                        cs[c, CS_PHASE] = PHASE_BAND if band and rt <= half_w else PHASE_COMPRESSION
                        entry_scale[c] = -1.0
                        if rec_episodes:
                            rec.open_episode(cs, c, t, rt)
                        else:
                            cs[c, CS_ENTRY_SPEED] = rt
                elif event_kind == EV_SWITCH or event_kind == EV_RELOAD:
                    cs[c, CS_PHASE] = event_target
                else:
                    if rec_episodes:
                        # a contact that only touched (no overlap) is no episode, as in the reference
                        rec.close_episode(cs, c, t, -rt, recording and cs[c, CS_START] >= record_from
                                          and cs[c, CS_MAX_OVERLAP] > 0.0, episodes, cnt, ft)
                    else:
                        cs[c, CS_PHASE] = PHASE_OPEN
                _accelerations(x, v, w_off, w_vel, cs, force, k1, m, radius, diameter, k_grain, k_wall,
                               eta_eff, half_w, x_left0, x_right0, g)
            for c in range(1, n):
                if cf_end[c] <= t:
                    # ---- a closed-form pair leaves ----
                    cnt[CN_EVENTS] += 1
                    s = cf_end[c] - cf_start[c]
                    u = cf_speed[c]
                    xcm = cf_xcm[c] + cf_vcm[c] * s + 0.5 * g * s * s
                    vcm = cf_vcm[c] + g * s
                    x[c - 1] = xcm - radius
                    x[c] = xcm + radius
                    restitution = math.sqrt(cf_ratio[c])
                    v[c - 1] = vcm - 0.5 * restitution * u
                    v[c] = vcm + 0.5 * restitution * u
                    k1[c - 1] = g
                    k1[c] = g
                    cf_grain[c - 1] = -1
                    cf_grain[c] = -1
                    dmax = (1.25 * mu_grain * u * u / k_grain) ** 0.4
                    t_comp = I_TIME * dmax / u
                    if rec_energy:
                        e_rel = 0.5 * mu_grain * u * u
                        pe_comp = e_rel * dmax / u * I_ELASTIC
                        pe_sep = pe_comp / root_eta
                        t_sep = t_comp / root_eta
                        ke_rel = e_rel * t_comp - pe_comp + eta_eff * (e_rel * t_sep - pe_sep)
                        w0 = cf_vcm[c]
                        ke_cm = 0.5 * mass_pair * (w0 * w0 * s + w0 * g * s * s + g * g * s * s * s / 3.0)
                        per[p, PA_KINETIC_INT] += ke_cm + ke_rel
                        per[p, PA_ELASTIC_INT] += pe_comp + pe_sep
                        per[p, PA_DISSIPATED] += (1.0 - cf_ratio[c]) * e_rel
                    if rec_episodes:
                        rec.open_episode(cs, c, cf_start[c], u)
                        rec.follow_episode(cs, c, cf_start[c] + t_comp, k_grain * dmax * math.sqrt(dmax),
                                           dmax)
                        rec.close_episode(cs, c, cf_end[c], restitution * u,
                                          cf_start[c] >= record_from, episodes, cnt, ft)
                    cf_end[c] = math.inf
            if rec_trajectory and t >= record_from and rec.sample_due(ks, t):
                rec.take_sample(t, x, v, x_left0 + w_off, x_right0 + w_off, force[0], force[n], traj,
                                windows, interval, ks, cnt, ft)
            if cnt[CN_STATUS] != OK:
                ks[KS_TIME] = t
                return cnt[CN_STATUS]
        # once a period: a non-finite state stops the run (NaN never passes a comparison above)
        for i in range(n):
            if not (math.isfinite(x[i]) and math.isfinite(v[i])):
                rec.fail(cnt, ft, NOT_FINITE, i, t, x[i])
                ks[KS_TIME] = t
                return cnt[CN_STATUS]
    ks[KS_TIME] = t
    for i in range(n):
        a[i] = k1[i]
    return OK


@njit(cache=True, **NO_REFCOUNT)
def _pair_window(c, t, x, v, cs, cf_grain, u, m, radius, diameter, k_grain, k_wall, eta_eff, amp,
                 om, x_left0, x_right0, g, amax, v0, overlap_limit, horizon, wall_motion):
    """Duration [s] of contact c = (c-1, c) if it can be resolved in closed form, else -1.

    Closed form needs a pair that touches nothing else until it ends. During
    the contact each grain stays within its radius of the free centre of mass
    X(s), so grain c-1 lies right of X(s) - R and grain c left of X(s) + R. Each
    neighbour must be provably free over the window: its other contact cannot
    start (the next-but-one grain is bounded by the speed vb, the wall by its
    speed and acceleration bounds), so its flight is exact. All bounds are
    concave or linear in s, so checking both ends of the window suffices.
    """
    n = x.shape[0]
    mu = 0.5 * m
    dmax = (1.25 * mu * u * u / k_grain) ** 0.4
    if dmax > overlap_limit:
        return -1.0
    tau = I_TIME * dmax / u * (1.0 + 1.0 / math.sqrt(eta_eff))
    if t + tau >= horizon:
        return -1.0
    # the neighbours' contacts with the pair and with their other side must be open
    for cc in range(max(c - 2, 0), min(c + 2, n) + 1):
        if cc != c and cs[cc, CS_PHASE] != PHASE_OPEN:
            return -1.0
    # speed bound: no grain holds more than the chain's energy, plus 2 v0 from a wall bounce
    off, vw, _ = _wall_offset(t, amp, om, wall_motion)
    energy2 = 0.0                         # twice the energy per unit mass [m^2/s^2]
    for i in range(n):
        energy2 += v[i] * v[i]
    for cc in range(n + 1):
        if cs[cc, CS_PHASE] != PHASE_OPEN:
            dl, _ = _overlap(cc, n, x, v, radius, diameter, x_left0 + off, x_right0 + off, vw)
            if dl > 0.0:
                energy2 += 0.8 * k_wall * dl * dl * math.sqrt(dl) / m
    vb = math.sqrt(energy2) + 2.0 * v0 + abs(g) * tau
    xcm = 0.5 * (x[c - 1] + x[c])
    vcm = 0.5 * (v[c - 1] + v[c])
    curv = abs(g) + amax
    for side in range(2):
        # lower bounds of the gaps between the pair and its neighbour, at s = 0 and s = tau
        if side == 0:
            j = c - 2            # neighbour grain on the left, or the wall if -1
        else:
            j = c + 1
        for s_i in range(2):
            s = 0.0 if s_i == 0 else tau
            xc = xcm + vcm * s + 0.5 * g * s * s
            if j < 0 or j >= n:
                wall = (x_left0 if j < 0 else x_right0) + off
                # wall position bound: x_w(t + s) within vw s +- curv s^2 / 2 of its track
                if j < 0:
                    gap = (xc - diameter) - (wall + vw * s + 0.5 * curv * s * s)
                else:
                    gap = (wall + vw * s - 0.5 * curv * s * s) - (xc + diameter)
            else:
                if cf_grain[j] >= 0:
                    return -1.0
                xj = x[j] + v[j] * s + 0.5 * g * s * s
                if side == 0:
                    gap = (xc - radius) - xj - diameter
                else:
                    gap = xj - (xc + radius) - diameter
                if gap > 0.0:
                    # the neighbour's other side: next grain (speed bound) or the wall
                    jj = j - 1 if side == 0 else j + 1
                    if jj < 0 or jj >= n:
                        wall = (x_left0 if jj < 0 else x_right0) + off
                        if jj < 0:
                            gap = min(gap, xj - radius - (wall + vw * s + 0.5 * curv * s * s))
                        else:
                            gap = min(gap, (wall + vw * s - 0.5 * curv * s * s) - xj - radius)
                    else:
                        if cf_grain[jj] >= 0:
                            return -1.0
                        if side == 0:
                            gap = min(gap, xj - (x[jj] + vb * s) - diameter)
                        else:
                            gap = min(gap, (x[jj] - vb * s) - xj - diameter)
            if not gap > 0.0:
                return -1.0
    return tau
