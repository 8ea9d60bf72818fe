"""Closed-form pairs: an isolated grain-grain contact resolved without a step.

The pair's centre of mass flies freely; the overlap obeys
mu delta'' = -eta k delta^1.5 and the pair leaves after
tau = (delta_max / u) I_t (1 + eta^-1/2) at sqrt(eta) u
(:mod:`granpipe.kernels.contact`). A pair is taken only when a conservative
bound proves that no third body or wall can touch either grain before it
ends (:func:`pair_window`), and when it ends before the period's end: every
period starts with all grains at one time and no pair open. So the pairs are
per-call scratch (:class:`Pairs`), empty at every period boundary, never
kernel state. Its energy integrals are analytic, and so is its state inside
the window (:func:`pair_grains_at`), which trajectory samples read: a pair
never waits for a sample.
"""

import math
from collections import namedtuple

import numpy as np

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels import contact as law
from granpipe.kernels import recorders as rec
from granpipe.kernels.chain import wall_offset
from granpipe.kernels.layout import (
    CS_PHASE, PA_DISSIPATED, PA_ELASTIC_INT, PA_KINETIC_INT, PHASE_OPEN, SC_EVENTS,
)

# Gauss-Legendre nodes and weights on [0, 1] for the Hertz time integral (_hertz_time):
# 12 nodes reach rounding (3e-16 against the incomplete beta function,
# tests/test_observation.py::test_pair_interior_follows_the_hertz_law).
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(12)
_GL_NODES = 0.5 * (_GL_NODES + 1.0)
_GL_WEIGHTS = 0.5 * _GL_WEIGHTS
PSI_PEAK = (0.5 * math.pi) ** 0.8
"""The compression's end in the variable psi of :func:`_hertz_time`."""

Pairs = namedtuple("Pairs", ["end", "start", "xcm", "vcm", "speed", "ratio", "grain", "soonest"])
"""Closed-form pairs by contact c (float64[C]): end time (inf: none) and start [s],
centre of mass [m] and its velocity [m/s] at the start, entry speed [m/s],
kinetic-energy ratio; grain: int64[N], the contact of a grain's pair or -1;
soonest: float64[1], the earliest end among them [s] (inf: none), so that the
driver's every move need not scan the chain for it."""


# why pair_window refuses a pair (negative, so that any of them reads "no pair")
NO_PAIR_OVERLAP = -1.0            # its peak overlap would pass integration.max_overlap_fraction
NO_PAIR_HORIZON = -2.0            # it would end after the horizon (period end, next sample)
NO_PAIR_NEIGHBOUR_CLOSED = -3.0   # a contact next to it is closed
NO_PAIR_NEIGHBOUR_PAIR = -4.0     # a neighbour is in a closed-form pair itself
NO_PAIR_GAP = -5.0                # a neighbour or a wall may touch it within the window


@njit(cache=True)
def no_pairs(n):
    end = np.full(n + 1, math.inf)
    return Pairs(end=end, start=end.copy(), xcm=end.copy(), vcm=end.copy(), speed=end.copy(),
                 ratio=end.copy(), grain=np.full(n, -1, np.int64), soonest=np.full(1, math.inf))


@njit(cache=True, **NO_REFCOUNT)
def pair_window(c, t, u, horizon, state, pairs, chain, stepping, wall_motion):
    """Duration [s] of contact c = (c-1, c), starting at t [s] at approach speed
    u [m/s], if it can be resolved in closed form before ``horizon``, else why not
    (a NO_PAIR_* code, negative).

    Closed form needs a pair that touches nothing else until it ends. During
    the contact each grain stays within its radius of the free centre of mass
    X(s), so grain c-1 lies right of X(s) - R and grain c left of X(s) + R. Each
    neighbour must be provably free over the window: its other contact cannot
    start (the next-but-one grain is bounded by the speed vb, the wall by its
    speed and acceleration bounds), so its flight is exact. All bounds are
    concave or linear in s, so checking both ends of the window suffices.
    """
    x, v, cs = state.x, state.v, state.contacts
    cf_grain = pairs.grain
    n = x.shape[0]
    m = chain.mass
    radius = chain.radius
    diameter = chain.diameter
    x_left0 = chain.x_left0
    x_right0 = chain.x_right0
    g = chain.gravity
    if law.peak_overlap(chain.k_grain, stepping.mu_grain_kg, u) > chain.overlap_limit:
        return NO_PAIR_OVERLAP
    tau = law.collision_duration(chain.k_grain, stepping.mu_grain_kg, u, chain.eta_sep)
    if t + tau >= horizon:
        return NO_PAIR_HORIZON
    # the neighbours' contacts with the pair and with their other side must be open
    for cc in range(max(c - 2, 0), min(c + 2, n) + 1):
        if cc != c and cs[cc, CS_PHASE] != PHASE_OPEN:
            return NO_PAIR_NEIGHBOUR_CLOSED
    # speed bound: no grain holds more than the chain's energy, plus twice the wall's peak speed from a bounce
    off, vw, _ = wall_offset(t, chain.amplitude, chain.omega, wall_motion)
    energy2 = 0.0                         # twice the energy per unit mass [m^2/s^2]
    for i in range(n):
        energy2 += v[i] * v[i]
    for cc in range(n + 1):
        if cs[cc, CS_PHASE] != PHASE_OPEN:
            dl, _ = law.overlap(cc, n, x, v, radius, diameter, x_left0 + off, x_right0 + off, vw)
            if dl > 0.0:
                # as if every contact were as stiff as a wall's
                energy2 += 2.0 * law.stored_energy(chain.k_wall, dl) / m
    vb = math.sqrt(energy2) + 2.0 * stepping.wall_speed_max_m_s + abs(g) * tau
    xcm = 0.5 * (x[c - 1] + x[c])
    vcm = 0.5 * (v[c - 1] + v[c])
    curv = abs(g) + stepping.wall_acc_max_m_s2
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
                    return NO_PAIR_NEIGHBOUR_PAIR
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
                            return NO_PAIR_NEIGHBOUR_PAIR
                        if side == 0:
                            gap = min(gap, xj - (x[jj] + vb * s) - diameter)
                        else:
                            gap = min(gap, (x[jj] - vb * s) - xj - diameter)
            if not gap > 0.0:
                return NO_PAIR_GAP
    return tau


@njit(cache=True, inline="always")
def open_pair(c, t, tau, speed, state, pairs, chain, stepping):
    """Start the closed-form pair of contact c at t [s], approach speed [m/s],
    lasting tau [s] under the exact law."""
    x, v = state.x, state.v
    pairs.ratio[c] = chain.eta_sep
    if stepping.band:
        # the ramp's leading-order corrections (contact.ramp_collision_coefficients):
        # duration (shorter: D < 0, so the window proven above still holds)
        # and energy ratio
        dmax = law.peak_overlap(chain.k_grain, stepping.mu_grain_kg, speed)
        tau += law.ramp_duration_shift(stepping.ramp_d, stepping.mu_grain_kg, chain.switch_width, chain.k_grain,
                                       dmax)
        pairs.ratio[c] += stepping.ramp_c * (chain.switch_width / speed) ** 2
    pairs.end[c] = t + tau
    pairs.soonest[0] = min(pairs.soonest[0], pairs.end[c])
    pairs.start[c] = t
    pairs.xcm[c] = 0.5 * (x[c - 1] + x[c])
    pairs.vcm[c] = 0.5 * (v[c - 1] + v[c])
    pairs.speed[c] = speed
    pairs.grain[c - 1] = c
    pairs.grain[c] = c


@njit(cache=True, inline="always")
def release_pairs(flags, chain, stepping, state, recordings, pairs, t, p):
    """Let every pair that has ended by t leave: grains at their exit state, the
    collision's energy integrals into period p, its episode recorded. Returns
    whether one did (the grains fly again)."""
    if pairs.soonest[0] > t:
        return False
    x, v, cs = state.x, state.v, state.contacts
    n = x.shape[0]
    g = chain.gravity
    released = False
    soonest = math.inf
    for c in range(1, n):
        if pairs.end[c] > t:
            soonest = min(soonest, pairs.end[c])
        if pairs.end[c] <= t:
            released = True
            state.counters[SC_EVENTS] += 1
            s = pairs.end[c] - pairs.start[c]
            u = pairs.speed[c]
            xcm = pairs.xcm[c] + pairs.vcm[c] * s + 0.5 * g * s * s
            vcm = pairs.vcm[c] + g * s
            x[c - 1] = xcm - chain.radius
            x[c] = xcm + chain.radius
            restitution = math.sqrt(pairs.ratio[c])
            v[c - 1] = vcm - 0.5 * restitution * u
            v[c] = vcm + 0.5 * restitution * u
            pairs.grain[c - 1] = -1
            pairs.grain[c] = -1
            dmax = law.peak_overlap(chain.k_grain, stepping.mu_grain_kg, u)
            if flags.energy:
                ke_rel, pe_int, e_rel = law.collision_integrals(stepping.mu_grain_kg, u, dmax, chain.eta_sep,
                                                                stepping.root_eta)
                vcm0 = pairs.vcm[c]
                ke_cm = 0.5 * stepping.mass_pair_kg * (vcm0 * vcm0 * s + vcm0 * g * s * s
                                                       + g * g * s * s * s / 3.0)
                per_period = recordings.per_period
                per_period[p, PA_KINETIC_INT] += ke_cm + ke_rel
                per_period[p, PA_ELASTIC_INT] += pe_int
                per_period[p, PA_DISSIPATED] += (1.0 - pairs.ratio[c]) * e_rel
            if flags.episodes:
                start = pairs.start[c]
                rec.open_episode(cs, c, start, u)
                rec.follow_episode(cs, c, start + law.time_to_peak(dmax, u),
                                   law.elastic_force(chain.k_grain, dmax), dmax)
                rec.close_episode(cs, c, pairs.end[c], restitution * u, start >= chain.record_from, recordings)
            pairs.end[c] = math.inf
    pairs.soonest[0] = soonest
    return released


@njit(cache=True, inline="always")
def _hertz_time(psi):
    """Normalised time u t / delta_max [1] at which an elastic Hertz compression from
    overlap 0 at speed u reaches z = delta / delta_max = sin(theta)^(4/5), theta = psi^(5/4).

    From (dz/dtau)^2 + z^2.5 = 1: dtau/dtheta = (4/5) sin(theta)^(-1/5), whose
    singularity at 0 the variable psi = theta^(4/5) removes: dtau/dpsi =
    (theta / sin theta)^(1/5) = 1 + theta^2 / 30 + O(theta^4), within [1, 1.1].
    The term theta^2 / 30 = psi^2.5 / 30, not smooth at 0, is integrated exactly,
    the smooth rest by Gauss-Legendre."""
    total = 0.0
    for j in range(_GL_NODES.shape[0]):
        th = (psi * _GL_NODES[j]) ** 1.25
        g = (th / math.sin(th)) ** 0.2 if th > 0.0 else 1.0
        total += _GL_WEIGHTS[j] * (g - th * th / 30.0)
    return psi * total + psi ** 3.5 / 105.0


@njit(cache=True)
def hertz_compression(tau):
    """(z, r) of an elastic Hertz compression at normalised time tau = u t / delta_max
    in [0, I_t] [1]: the overlap over the peak overlap and the overlap rate over the
    approach speed (r = sqrt(1 - z^2.5)), by Newton's method on psi (_hertz_time,
    whose slope lies within [1, 1.1])."""
    psi = min(max(tau, 0.0), PSI_PEAK)
    for _ in range(40):
        th = psi ** 1.25
        slope = (th / math.sin(th)) ** 0.2 if th > 0.0 else 1.0
        nxt = min(max(psi - (_hertz_time(psi) - tau) / slope, 0.0), PSI_PEAK)
        done = abs(nxt - psi) <= 1e-15
        psi = nxt
        if done:
            break
    th = psi ** 1.25
    return math.sin(th) ** 0.8, math.cos(th)


@njit(cache=True, **NO_REFCOUNT)
def pair_grains_at(c, time_s, pairs, chain, stepping):
    """(x_left, x_right [m], v_left, v_right [m/s]) of the grains of contact c's open
    closed-form pair at time_s in its window, for the trajectory samples.

    The centre of mass flies; the overlap follows the exact law, compression at
    eta = 1 from the start and separation along eta F_el back from the pair's end
    (eta = pairs.ratio: under the ramp, its corrected energy ratio, so the
    interior's peak carries the ramp's O(w/u) in place of the band passage), so
    that the state is continuous at both ends of the window."""
    g = chain.gravity
    s = time_s - pairs.start[c]
    u = pairs.speed[c]
    xcm = pairs.xcm[c] + pairs.vcm[c] * s + 0.5 * g * s * s
    vcm = pairs.vcm[c] + g * s
    dmax = law.peak_overlap(chain.k_grain, stepping.mu_grain_kg, u)
    t_peak = law.time_to_peak(dmax, u)
    if s <= t_peak:
        z, r = hertz_compression(s * u / dmax)
        rate = u * r
    else:
        exit_speed = math.sqrt(pairs.ratio[c]) * u
        z, r = hertz_compression((pairs.end[c] - time_s) * exit_speed / dmax)
        rate = -exit_speed * r
    half = 0.5 * dmax * z
    return xcm - chain.radius + half, xcm + chain.radius - half, vcm + 0.5 * rate, vcm - 0.5 * rate
