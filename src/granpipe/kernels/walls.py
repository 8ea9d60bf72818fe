"""The walls' motion inside the event integrator: exact at an anchor, rotated within steps.

Both walls move as A sin(omega t). The event integrator keeps (sin omega t,
cos omega t) of the current time and advances them over a numerical step h
by the rotation through omega h, whose sine and cosine are short Taylor
series: a step is at most T / 1000 (event.STEPS_PER_PERIOD_MIN), so
|omega h| <= 2 pi / 1000 and the series below are exact to rounding
(truncation below 1e-28). Four multiplications and additions replace the two
libm calls (sin and cos, about 20 % of a step's time at N = 5) that each step
and each half step needed. The rounding of the rotation accumulates by about
one unit in the last place a step, so the integrator re-anchors to the exact
sin and cos at every event, flight and period start (tests/test_walls.py).
"""

import math

from granpipe.kernels.compiled import njit

ROTATION_MAX = 2.0 * math.pi / 1000.0
"""Largest omega h [rad] that :func:`rotation` is exact to rounding for."""


@njit(cache=True, inline="always")
def rotation(angle):
    """(cos(angle) - 1, sin(angle)) for |angle| <= ROTATION_MAX [rad], by Taylor series
    (the minus one keeps the small part exact)."""
    a2 = angle * angle
    sine = angle * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
    cos_m1 = -0.5 * a2 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)))
    return cos_m1, sine


@njit(cache=True, inline="always")
def anchor(t, om, wall_motion):
    """(sin omega t, cos omega t), exactly; (0, 1) without wall motion."""
    if wall_motion:
        return math.sin(om * t), math.cos(om * t)
    return 0.0, 1.0


@njit(cache=True, inline="always")
def advance(sin0, cos0, om, h):
    """(sin, cos) of omega (t + h) from those at t, by the rotation through omega h."""
    cos_m1, sine = rotation(om * h)
    return sin0 + (sin0 * cos_m1 + cos0 * sine), cos0 + (cos0 * cos_m1 - sin0 * sine)


@njit(cache=True, inline="always")
def walls(sin_t, cos_t, amp, om):
    """Wall displacement [m], velocity [m/s], acceleration [m/s^2] from (sin, cos) of
    omega t (as :func:`granpipe.kernels.chain.wall_offset`)."""
    return amp * sin_t, amp * om * cos_t, -amp * om * om * sin_t
