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
def _wall_force(k, cs, c, n, x_grain, v_grain, off, vw):
    """Force [N] of wall contact c on the grain at x_grain [m], v_grain [m/s] with the
    walls displaced by off [m] moving at vw [m/s], in the contact's phase."""
    phase = cs[c, CS_PHASE]
    if phase == PHASE_OPEN:
        return 0.0
    if c == 0:
        d = k.x_left0 + off + k.radius - x_grain
        rate = vw - v_grain
    else:
        d = x_grain + k.radius - (k.x_right0 + off)
        rate = v_grain - vw
    if d <= 0.0:
        return 0.0
    return law.eta(phase, rate, k.eta_sep, k.half_width) * law.elastic_force(k.k_wall, d)


@njit(cache=True, **NO_REFCOUNT)
def _sample(fl, k, e, state, recordings, role, pairs, st, t, h, stepped, ts):
    """Write the sample at ts [s] of the move from t: stepped grains (if ``stepped``)
    from the step of length h [s] ending at (st.x1, st.v1, st.acc_end), pairs from
    their closed form, the other grains flown from the state at t."""
    x, v = state.x, state.v
    n = x.shape[0]
    s_row = rec.sample_row(recordings, ts)
    if s_row < 0:
        return
    traj = recordings.trajectory
    s = ts - t
    g = k.gravity
    th = s / h if stepped else 0.0
    for i in range(n):
        if pairs.grain[i] >= 0:
            continue
        if stepped and (role[i] == ACTIVE or role[i] == HALO):
            xi = _hermite(th, h, x[i], v[i], st.x1[i], st.v1[i])
            vi = _hermite(th, h, v[i], st.acc[i], st.v1[i], st.acc_end[i])
        else:
            xi = x[i] + v[i] * s + 0.5 * g * s * s
            vi = v[i] + g * s
        traj[s_row, 1 + i] = xi
        traj[s_row, 1 + n + i] = vi
    for c in range(1, n):
        if pairs.grain[c] == c:
            xl, xr, vl, vr = pair_grains_at(c, ts, pairs, k, e)
            traj[s_row, c] = xl
            traj[s_row, 1 + c] = xr
            traj[s_row, n + c] = vl
            traj[s_row, 1 + n + c] = vr
    off, vw, _ = wall_offset(ts, k.amplitude, k.omega, fl.wall_motion)
    cs = state.contacts
    f_left = _wall_force(k, cs, 0, n, traj[s_row, 1], traj[s_row, 1 + n], off, vw)
    f_right = _wall_force(k, cs, n, n, traj[s_row, n], traj[s_row, 2 * n], off, vw)
    rec.close_sample(s_row, ts, k.x_left0 + off, k.x_right0 + off, f_left, f_right, k.sample_interval, state,
                     recordings)


@njit(cache=True, **NO_REFCOUNT)
def samples_in_move(fl, k, e, state, recordings, role, pairs, st, t, t_new, h, stepped):
    """Take every sample due in [t, t_new) of a move from the state at t: a free
    flight (``stepped`` False) or a step of length h [s] whose end is in st (x1, v1,
    acc_end, accelerations at its start in acc). Reads the state, changes nothing of it
    but the sample schedule."""
    while state.scalars[KS_NEXT_SAMPLE] < t_new and recordings.counts[RC_STATUS] == OK:
        ts = state.scalars[KS_NEXT_SAMPLE]
        if ts < k.record_from:
            rec.skip_sample(k.sample_interval, state, recordings)
        else:
            _sample(fl, k, e, state, recordings, role, pairs, st, t, h, stepped, ts)


@njit(cache=True, **NO_REFCOUNT)
def samples_at_end(fl, k, e, state, recordings, role, pairs, st, t):
    """Take a sample due exactly at t [s], the kernel call's end (all grains at t, no
    pair open: a period boundary)."""
    if state.scalars[KS_NEXT_SAMPLE] <= t and t >= k.record_from:
        _sample(fl, k, e, state, recordings, role, pairs, st, t, 0.0, False, state.scalars[KS_NEXT_SAMPLE])
