"""The event integrator's wall motion: (sin, cos) advanced by a rotation instead of libm."""

import math

import numpy as np
import pytest

from granpipe.kernels import walls
from granpipe.kernels.event import STEPS_PER_PERIOD_MIN


@pytest.mark.parametrize("fraction", [1e-6, 1e-3, 0.1, 0.5, 1.0])
def test_rotation_is_exact_to_rounding_up_to_its_largest_angle(fraction):
    # a sine series cut after angle^3 / 6 errs by ~1e-11 of its size at the
    # largest angle, far beyond 4 ulp (the terms past angle^5 are below rounding)
    for sign in (1.0, -1.0):
        angle = sign * fraction * walls.ROTATION_MAX
        cos_m1, sine = walls.rotation(angle)
        # cos - 1 = -2 sin^2(a/2), computed without cancellation
        assert cos_m1 == pytest.approx(-2.0 * math.sin(0.5 * angle) ** 2, rel=4e-16, abs=0.0)
        assert sine == pytest.approx(math.sin(angle), rel=4e-16, abs=0.0)


def test_the_longest_step_stays_within_the_rotation_range():
    assert 2.0 * math.pi / STEPS_PER_PERIOD_MIN <= walls.ROTATION_MAX


def test_advancing_over_a_period_of_steps_drifts_by_rounding_only():
    # a whole period of the longest steps with no event to re-anchor: the
    # rounding accumulates like a random walk, far below every tolerance (1e-9 A)
    om = 2.0 * math.pi * 50.0
    h = 1.0 / 50.0 / STEPS_PER_PERIOD_MIN
    t0 = 0.0123
    s, c = walls.anchor(t0, om, True)
    rng = np.random.default_rng(0)
    t = t0
    for _ in range(int(STEPS_PER_PERIOD_MIN)):
        dt = h * rng.uniform(0.1, 1.0)
        s, c = walls.advance(s, c, om, dt)
        t += dt
    assert abs(s - math.sin(om * t)) < 1e-13
    assert abs(c - math.cos(om * t)) < 1e-13
    assert walls.anchor(t, om, False) == (0.0, 1.0)


def test_walls_match_the_reference_wall_offset():
    from granpipe.kernels.chain import wall_offset

    amp, om, t = 1.3e-3, 2.0 * math.pi * 25.0, 0.0377
    s, c = walls.anchor(t, om, True)
    assert walls.walls(s, c, amp, om) == pytest.approx(wall_offset(t, amp, om, True), rel=1e-15)
