"""Trajectory samples of the event integrator, read off its moves: observation never steers.

A sample at time ts inside a move from t to t_new (a free flight, or a
numerical step of the clusters) is computed from what the move already knows,
so no flight, step or closed-form pair ends at a sample and a run with a
trajectory is bit for bit the run without (tests/test_observation.py):

======================  ======================================================
free grain              its exact flight from t (kernels.flight)
stepped grain           the step's cubic Hermite interpolants, of x from
                        (x, v) and of v from (v, a) at both ends (the cubic
                        that kernels.locate finds the step's events on)
grain in a closed-form  the pair's closed form at ts (kernels.pairs)
pair
wall force              the law at the interpolated overlap and rate, in the
                        contact's phase during the move (events fall on a
                        move's end, so the phase is constant inside it)
======================  ======================================================

A move takes the samples in [t, t_new); the sample at a move's end is the
next move's first, and the one at a kernel call's end is taken there
(:func:`samples_at_end`). Samples due before the recording starts are passed
over (transient periods record nothing).
"""

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels import contact as law
from granpipe.kernels import recorders as rec
from granpipe.kernels.chain import wall_offset
from granpipe.kernels.cluster import ACTIVE, HALO
from granpipe.kernels.layout import CS_PHASE, KS_NEXT_SAMPLE, OK, PHASE_OPEN, RC_STATUS
from granpipe.kernels.pairs import pair_grains_at


@njit(cache=True, inline="always")
def _hermite(th, h, y0, dy0, y1, dy1):
    """The cubic Hermite interpolant at th in [0, 1] of a step of length h [s] from
    values y0, y1 and their time derivatives dy0, dy1 at its ends."""
    t2 = th * th
    t3 = t2 * th
    return ((2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + th) * h * dy0
            + (3.0 * t2 - 2.0 * t3) * y1 + (t3 - t2) * h * dy1)


@njit(cache=True, **NO_REFCOUNT)
def _wall_force(chain, cs, c, n, x_grain, v_grain, off, vw):
    """Force [N] of wall contact c on the grain at x_grain [m], v_grain [m/s] with the
    walls displaced by off [m] moving at vw [m/s], in the contact's phase."""
    phase = cs[c, CS_PHASE]
    if phase == PHASE_OPEN:
        return 0.0
    if c == 0:
        d = chain.x_left0 + off + chain.radius - x_grain
        rate = vw - v_grain
    else:
        d = x_grain + chain.radius - (chain.x_right0 + off)
        rate = v_grain - vw
    if d <= 0.0:
        return 0.0
    return law.eta(phase, rate, chain.eta_sep, chain.half_width) * law.elastic_force(chain.k_wall, d)


@njit(cache=True, **NO_REFCOUNT)
def _sample(flags, chain, stepping, state, recordings, role, pairs, stages, t, h, stepped, ts):
    """Write the sample at ts [s] of the move from t: stepped grains (if ``stepped``)
    from the step of length h [s] ending at (stages.x1, stages.v1, stages.acc_end), pairs from
    their closed form, the other grains flown from the state at t."""
    x, v = state.x, state.v
    n = x.shape[0]
    s_row = rec.sample_row(recordings, ts)
    if s_row < 0:
        return
    traj = recordings.trajectory
    s = ts - t
    g = chain.gravity
    th = s / h if stepped else 0.0
    for i in range(n):
        if pairs.grain[i] >= 0:
            continue
        if stepped and (role[i] == ACTIVE or role[i] == HALO):
            xi = _hermite(th, h, x[i], v[i], stages.x1[i], stages.v1[i])
            vi = _hermite(th, h, v[i], stages.acc[i], stages.v1[i], stages.acc_end[i])
        else:
            xi = x[i] + v[i] * s + 0.5 * g * s * s
            vi = v[i] + g * s
        traj[s_row, 1 + i] = xi
        traj[s_row, 1 + n + i] = vi
    for c in range(1, n):
        if pairs.grain[c] == c:
            xl, xr, vl, vr = pair_grains_at(c, ts, pairs, chain, stepping)
            traj[s_row, c] = xl
            traj[s_row, 1 + c] = xr
            traj[s_row, n + c] = vl
            traj[s_row, 1 + n + c] = vr
    off, vw, _ = wall_offset(ts, chain.amplitude, chain.omega, flags.wall_motion)
    cs = state.contacts
    f_left = _wall_force(chain, cs, 0, n, traj[s_row, 1], traj[s_row, 1 + n], off, vw)
    f_right = _wall_force(chain, cs, n, n, traj[s_row, n], traj[s_row, 2 * n], off, vw)
    rec.close_sample(s_row, ts, chain.x_left0 + off, chain.x_right0 + off, f_left, f_right, chain.sample_interval,
                     state, recordings)


@njit(cache=True, **NO_REFCOUNT)
def samples_in_move(flags, chain, stepping, state, recordings, role, pairs, stages, t, t_new, h, stepped):
    """Take every sample due in [t, t_new) of a move from the state at t: a free
    flight (``stepped`` False) or a step of length h [s] whose end is in stages (x1, v1,
    acc_end, accelerations at its start in acc). Reads the state, changes nothing of it
    but the sample schedule."""
    while state.scalars[KS_NEXT_SAMPLE] < t_new and recordings.counts[RC_STATUS] == OK:
        ts = state.scalars[KS_NEXT_SAMPLE]
        if ts < chain.record_from:
            rec.skip_sample(chain.sample_interval, state, recordings)
        else:
            _sample(flags, chain, stepping, state, recordings, role, pairs, stages, t, h, stepped, ts)


@njit(cache=True, **NO_REFCOUNT)
def samples_at_end(flags, chain, stepping, state, recordings, role, pairs, stages, t):
    """Take a sample due exactly at t [s], the kernel call's end (all grains at t, no
    pair open: a period boundary)."""
    if state.scalars[KS_NEXT_SAMPLE] <= t and t >= chain.record_from:
        _sample(flags, chain, stepping, state, recordings, role, pairs, stages, t, 0.0, False,
                state.scalars[KS_NEXT_SAMPLE])
