"""Free flight, exactly: a grain in no closed contact moves under the constant force
m g, and the next contact among such grains is found without a step.

Grain-grain contact times are closed-form; a grain-wall contact time is the
first root of the gap against the sine wall, found by conservative
advancement: the gap's second derivative is bounded by |g| + A omega^2, so
the quadratic lower bound from the gap and its rate says how far time can
safely jump without touching. No root can be skipped, grazing included
(tests/test_event.py::test_grazing_wall_contact_is_never_missed).
"""

import math

from granpipe.kernels.chain import wall_offset
from granpipe.kernels.cluster import FREE, is_watched_by_flight
from granpipe.kernels.compiled import njit

# Gap below which a free-flight root counts as reached [in units of the radius]:
# a timing error of about 1e-12 R / v, far below every tolerance.
GAP_TOL = 1.0e-12
# Conservative advancement stops after this many jumps and simply lands there
# (then starts again): only an exactly tangential approach can need more.
MAX_JUMPS = 200


@njit(cache=True, inline="always")
def next_contact(chain, wall_motion, x, v, role, t, horizon):
    """(time [s], contact) of the first contact that starts in [t, horizon] among those
    whose grains fly (no side active or in a closed-form pair: kernels.cluster's roles);
    contact -1 if none does."""
    n = x.shape[0]
    t_new = horizon
    event_c = -1
    for c in range(1, n):
        if not is_watched_by_flight(role, c, n):
            continue
        closing = v[c - 1] - v[c]
        if closing > 0.0:
            gap = x[c] - x[c - 1] - chain.diameter
            tc = t + max(gap, 0.0) / closing
            if tc < t_new:
                t_new = tc
                event_c = c
    for side in range(2):
        c = 0 if side == 0 else n
        if not is_watched_by_flight(role, c, n):
            continue
        i = 0 if side == 0 else n - 1
        tw, touches = wall_contact_time(side, x[i], v[i], t, t_new, chain.gravity, chain.radius,
                                        chain.x_left0 if side == 0 else chain.x_right0,
                                        chain.amplitude, chain.omega, wall_motion)
        if tw < t_new:
            t_new = tw
            event_c = c if touches else -1
        elif touches and tw == t_new:
            event_c = c
    return t_new, event_c


@njit(cache=True, inline="always")
def fly(chain, x, v, acc, role, dt):
    """Move the free grains exactly over dt [s]; returns their int (m/2) v^2 dt [J s]
    over the flight, exactly (one pass over the chain for both)."""
    g = chain.gravity
    ke_int = 0.0
    for i in range(x.shape[0]):
        if role[i] == FREE:
            ke_int += v[i] * v[i] * dt + v[i] * g * dt * dt + g * g * dt * dt * dt / 3.0
            x[i] += v[i] * dt + 0.5 * g * dt * dt
            v[i] += g * dt
            acc[i] = g
    return 0.5 * chain.mass * ke_int


@njit(cache=True)
def wall_contact_time(side, xi, vi, t, horizon, g, radius, x_wall0, amp, om, wall_motion):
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
        off, vw, aw = wall_offset(t + s, amp, om, wall_motion)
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
