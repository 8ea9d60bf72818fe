"""What every integrator reads from the scene: the flags and the params array, named.

:func:`read_flags` and :func:`read_chain` run once per kernel call and inline
into it, so their values are as cheap as the locals they replace; with the
flags a compile-time constant (the reference kernel), every disabled branch
folds away.
"""

import math
from collections import namedtuple

from granpipe.kernels.compiled import njit
from granpipe.kernels.layout import (
    F_DISSIPATION, F_ENERGY, F_EPISODES, F_GRAVITY, F_IMPACTS, F_TRAJECTORY, F_WALL_MOTION,
    P_AMPLITUDE, P_CLOSED_FORM, P_CONTACT_STEPS, P_DROP_RATIO, P_DT, P_END_TIME, P_ETA_SEP,
    P_FREQUENCY, P_GRAVITY, P_K_GRAIN, P_K_WALL, P_MASS, P_OMEGA, P_OVERLAP_LIMIT, P_RADIUS,
    P_RECORD_FROM, P_RELOAD_SPEED, P_STALL_MOVES, P_SWITCH, P_SWITCH_WIDTH, P_TRAJ_INTERVAL, P_X_LEFT0, P_X_RIGHT0,
    SWITCH_RAMP,
)

Flags = namedtuple("Flags", ["dissipation", "wall_motion", "gravity", "energy", "impacts", "episodes",
                             "trajectory"])
"""The kernels' switches, chosen from the scene (:func:`granpipe.simulate.flags_from_scene`);
the kernels take them as one int, bit i for field i (layout.F_*)."""

Chain = namedtuple("Chain", [
    "mass", "radius", "diameter", "k_grain", "k_wall",
    "eta_sep",          # eta in separation; 1 without dissipation
    "ramp",             # the ramp switch rule (else the hysteresis)
    "switch_width",     # the ramp's band width w [m/s]; 0 without dissipation or ramp
    "half_width",       # w / 2
    "reload_speed",     # hysteresis: rate [m/s] above which separation turns back
    "amplitude",        # wall amplitude [m]; 0 without wall motion
    "omega",
    "x_left0", "x_right0",
    "gravity",          # [m/s^2]; 0 without gravity
    "overlap_limit", "period", "drop_ratio", "sample_interval", "record_from", "end_time",
    "dt", "contact_steps", "closed_form",
    "stall_moves",      # event integrator: moves in a row without progress in time before it stops
])
"""The scene's scalars [SI] as the kernels use them (see layout.P_*)."""


@njit(cache=True, inline="always")
def read_flags(bits):
    return Flags((bits & F_DISSIPATION) != 0, (bits & F_WALL_MOTION) != 0, (bits & F_GRAVITY) != 0,
                 (bits & F_ENERGY) != 0, (bits & F_IMPACTS) != 0, (bits & F_EPISODES) != 0,
                 (bits & F_TRAJECTORY) != 0)


@njit(cache=True, inline="always")
def read_chain(params, flags):
    """The params array as a Chain, with the flags' effects applied."""
    ramp = params[P_SWITCH] == SWITCH_RAMP
    # (numba builds a tuple from plain values only: every condition before the call)
    width = params[P_SWITCH_WIDTH] if (flags.dissipation and ramp) else 0.0
    eta_sep = params[P_ETA_SEP] if flags.dissipation else 1.0
    amplitude = params[P_AMPLITUDE] if flags.wall_motion else 0.0
    gravity = params[P_GRAVITY] if flags.gravity else 0.0
    closed_form = params[P_CLOSED_FORM] > 0.0
    radius = params[P_RADIUS]
    return Chain(
        mass=params[P_MASS], radius=radius, diameter=2.0 * radius, k_grain=params[P_K_GRAIN],
        k_wall=params[P_K_WALL], eta_sep=eta_sep, ramp=ramp, switch_width=width, half_width=0.5 * width,
        reload_speed=params[P_RELOAD_SPEED], amplitude=amplitude, omega=params[P_OMEGA],
        x_left0=params[P_X_LEFT0], x_right0=params[P_X_RIGHT0], gravity=gravity,
        overlap_limit=params[P_OVERLAP_LIMIT], period=1.0 / params[P_FREQUENCY],
        drop_ratio=params[P_DROP_RATIO], sample_interval=params[P_TRAJ_INTERVAL],
        record_from=params[P_RECORD_FROM], end_time=params[P_END_TIME], dt=params[P_DT],
        contact_steps=params[P_CONTACT_STEPS], closed_form=closed_form, stall_moves=params[P_STALL_MOVES])


@njit(cache=True, inline="always")
def wall_offset(t, amp, om, wall_motion):
    """Wall displacement [m], velocity [m/s], acceleration [m/s^2] at t: both walls
    move together as A sin(omega t)."""
    if wall_motion:
        s = math.sin(om * t)
        c = math.cos(om * t)
        return amp * s, amp * om * c, -amp * om * om * s
    return 0.0, 0.0, 0.0
