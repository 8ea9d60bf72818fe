"""Event location: where in a numerical step a contact starts, switches or ends.

Over a step of length h the overlap is interpolated by the cubic Hermite
polynomial of its values and rates at both ends, th in [0, 1]; a contact
event is the first th at which that cubic (a start or end: overlap 0) or its
derivative (a switch: the overlap rate at a level) crosses zero in the right
direction. The step is then retaken to the event (granpipe.kernels.event).
"""

import math

from granpipe.kernels import probes as pr
from granpipe.kernels.cluster import SZ_WATCHED
from granpipe.kernels.compiled import njit
from granpipe.kernels.layout import CS_PHASE, PHASE_BAND, PHASE_COMPRESSION, PHASE_OPEN, PHASE_SEPARATION

EV_NONE = 0
EV_START = 1
EV_SWITCH = 2
EV_END = 3
EV_RELOAD = 4

NOT_IN_STEP = 2.0
"""What the crossing searches return when no crossing lies in [0, 1]."""

CROSSING_MARGIN = 1e-12
"""A rate's quadratic that keeps this share of its coefficients' size from its level
over the whole step cannot cross it: the search, whose evaluations err by a few
units in the last place, is skipped (_stays_below)."""


@njit(cache=True, inline="always")
def _cubic(b0, b1, b2, b3, th):
    return ((b3 * th + b2) * th + b1) * th + b0


@njit(cache=True)
def first_crossing(b0, b1, b2, b3, upward):
    """First th in [0, 1] where b0 + b1 th + b2 th^2 + b3 th^3 crosses zero upwards
    (from <= 0 to > 0) or downwards (from > 0 to <= 0); 2.0 if it does not.

    The cubic is split at its extrema into monotonic pieces, so a double
    crossing inside the interval (a grazing contact) is found too.
    """
    pr.count(pr.C_CROSSINGS, 1)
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


@njit(cache=True, inline="always")
def rate_crossing(beyond_at_start, level, upward, rate_end, b1, b2, b3, h):
    """First th at which the overlap rate crosses ``level`` [m/s] upwards (or
    downwards): 0 if it is already beyond at the step's start, NOT_IN_STEP if it
    cannot cross. The rate is the cubic's derivative over h, b1 + 2 b2 th + 3 b3 th^2;
    a quadratic that bends back (b3 < 0 upwards) may cross and return within the step."""
    if beyond_at_start:
        return 0.0
    if upward and rate_end <= level and b3 < 0.0:
        if _stays_below(b1 - h * level, 2.0 * b2, 3.0 * b3):
            pr.count(pr.C_CROSSINGS_SKIPPED, 1)
            return NOT_IN_STEP
    elif not upward and rate_end >= level and b3 > 0.0:
        if _stays_below(-(b1 - h * level), -2.0 * b2, -3.0 * b3):
            pr.count(pr.C_CROSSINGS_SKIPPED, 1)
            return NOT_IN_STEP
    if (rate_end > level or b3 < 0.0) if upward else (rate_end < level or b3 > 0.0):
        return first_crossing(b1 - h * level, 2.0 * b2, 3.0 * b3, 0.0, upward)
    return NOT_IN_STEP


@njit(cache=True, inline="always")
def _stays_below(q0, q1, q2):
    """Whether q0 + q1 th + q2 th^2 (q2 < 0) stays below zero on [0, 1] by a margin of
    CROSSING_MARGIN of its coefficients, far beyond the rounding of the search's own
    evaluations: then :func:`first_crossing` would find no crossing either, and
    is skipped (the common case: a closed contact's rate, bending back, far from
    its next level). Its maximum there is at an end or at the vertex -q1 / (2 q2)."""
    margin = CROSSING_MARGIN * (abs(q0) + abs(q1) + abs(q2))
    if q0 >= -margin or q0 + q1 + q2 >= -margin:
        return False
    # inside (0, 1) the vertex's value q0 - q1^2 / (4 q2), without dividing
    if 0.0 < q1 < -2.0 * q2:
        return 4.0 * q2 * q0 - q1 * q1 > -4.0 * q2 * margin
    return True


@njit(cache=True, inline="always")
def contact_event(phase, d0, r0, d1, r1, h, dissipation, stepping):
    """(th, event, phase after it) of the first event of a contact in a step of
    length h [s] from overlap d0 [m], rate r0 [m/s] to d1, r1; th = NOT_IN_STEP if
    none (the transitions: :func:`granpipe.kernels.event._event_periods`; the rate
    levels from ``stepping``, :class:`granpipe.kernels.event.Stepping`)."""
    band = stepping.band
    comp_exit = stepping.compression_exit_m_s
    band_exit = stepping.band_exit_m_s
    reload = stepping.reload_m_s
    b0 = d0
    b1 = h * r0
    b2 = -3.0 * d0 - 2.0 * h * r0 + 3.0 * d1 - h * r1
    b3 = 2.0 * d0 + h * r0 - 2.0 * d1 + h * r1
    th = NOT_IN_STEP
    kind = EV_NONE
    target = PHASE_OPEN
    if phase == PHASE_OPEN:
        if d1 > 0.0 or (r0 > 0.0 and r1 < 0.0):
            th = first_crossing(b0, b1, b2, b3, True)
            if th > 1.0 and d1 > 0.0:
                th = 0.0
            kind = EV_START
    elif phase == PHASE_COMPRESSION:
        # at the exit rate already: switch now, but not a contact that has just
        # started at rest (overlap 0, rate 0 without a band, or below it by
        # rounding) and is pressed on (the rate rises past the exit): switching
        # it at once ended and restarted it at once, over and over
        # (tests/test_hard_cases.py::test_a_chain_at_rest_under_gravity_settles,
        # ::test_a_falling_chain_that_lands_on_itself_goes_on)
        at_exit = r0 <= comp_exit and (d0 > 0.0 or r1 <= comp_exit)
        th = rate_crossing(at_exit, comp_exit, False, r1, b1, b2, b3, h)
        kind = EV_SWITCH
        target = PHASE_BAND if band else PHASE_SEPARATION
    elif d0 <= 0.0 and (phase == PHASE_SEPARATION or r0 < 0.0):
        # (a band contact that has just started at overlap 0 is growing; at rate 0
        # exactly, grains touching at one speed and pressed together, the step's
        # end decides: ending it at once restarted it at once, over and over, a
        # Zeno cascade that hung the kernel at Gamma 2 under gravity,
        # tests/test_hard_cases.py::test_touching_chain_under_gravity_does_not_hang)
        th = 0.0
        kind = EV_END
    else:
        if d1 <= 0.0 or (r0 < 0.0 and r1 > 0.0):
            th = first_crossing(b0, b1, b2, b3, False)
            kind = EV_END
        if phase == PHASE_BAND:
            # leave the band once the rate is BAND_MARGIN w beyond an edge
            th_r = rate_crossing(r0 > band_exit, band_exit, True, r1, b1, b2, b3, h)
            if th_r < th:
                th = th_r
                kind = EV_RELOAD
                target = PHASE_COMPRESSION
            th_r = rate_crossing(r0 < -band_exit, -band_exit, False, r1, b1, b2, b3, h)
            if th_r < th:
                th = th_r
                kind = EV_SWITCH
                target = PHASE_SEPARATION
        elif dissipation:
            th_r = rate_crossing(band and r0 >= reload, reload, True, r1, b1, b2, b3, h)
            if th_r < th:
                th = th_r
                kind = EV_RELOAD
                target = PHASE_BAND if band else PHASE_COMPRESSION
    return th, kind, target


@njit(cache=True, inline="always")
def first_event(cs, cluster, start, end, h, dissipation, stepping):
    """The step's first event among the watched contacts (kernels.cluster): (th in
    [0, 1] or NOT_IN_STEP, contact, event, next phase), from the overlaps and rates at
    the step's start and end."""
    best = NOT_IN_STEP
    best_c = -1
    best_kind = EV_NONE
    best_target = PHASE_OPEN
    for j in range(cluster.sizes[SZ_WATCHED]):
        c = cluster.watched[j]
        th, kind, target = contact_event(cs[c, CS_PHASE], start.overlap[c], start.rate[c], end.overlap[c],
                                         end.rate[c], h, dissipation, stepping)
        if th < best:
            best = th
            best_c = c
            best_kind = kind
            best_target = target
    return best, best_c, best_kind, best_target
