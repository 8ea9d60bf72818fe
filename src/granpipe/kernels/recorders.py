"""Recorders and faults that every kernel calls: O(1) memory per step.

Arrays in, arrays out, no I/O (layouts in :mod:`granpipe.kernels.layout`).
A full buffer or a fault sets a status code (:func:`fail`, with the one
classification of overlap faults and the one finiteness check) and the
kernel stops, so that the caller can grow the buffer and retake the call;
only once growing would pass the memory limit does the caller set
RC_DROP_WHEN_FULL, and a full buffer then counts what it cannot keep and
when that began (:func:`dropped`) while the run goes on. Both integrators'
period loops keep their per-period bookkeeping here (:func:`open_period`,
:func:`close_period`: the energy at the start, gravity's work, the
finiteness check) and feed the walls' forces to :func:`follow_walls`.

Impact counting (SPEC section 3): two impacts at a wall can merge into one
contact that never fully separates, so impacts are wall-force peaks, not
contact episodes. A sample is a peak when the force falls below
``drop_ratio`` times it before rising again, and it stands above the last
valley by the factor 1 / drop_ratio: with the default 0.5, a peak must be
twice the minima on both sides of it. Wiggles of a few per cent inside one
impact therefore never count twice, while two impacts whose force dips to
below half in between count as two.
"""

import math

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels.layout import (
    CS_ENTRY_SPEED, CS_MAX_OVERLAP, CS_PEAK_FORCE, CS_PEAK_TIME, CS_PHASE, CS_START, EP_CONTACT,
    EP_END, EP_ENTRY_SPEED, EP_EXIT_SPEED, EP_MAX_OVERLAP, EP_PEAK_FORCE, EP_PEAK_TIME, EP_START,
    EPISODES_FULL, FT_FIRST_EPISODE_DROPPED, FT_FIRST_PEAK_DROPPED, FT_TIME, FT_VALUE, IMPACTS_FULL,
    KS_NEXT_SAMPLE, NO_PROGRESS, NOT_FINITE, OK, ORDER_VIOLATED, OUTSIDE_TUBE, OVERLAP_TOO_LARGE,
    PA_ENERGY_START, PA_GRAVITY_WORK, PHASE_OPEN, PK_FORCE, PK_TIME, PK_WALL, PS_CAND_FORCE, PS_CAND_TIME,
    PS_TRACKING, PS_VALLEY, RC_DROP_WHEN_FULL,
    RC_EPISODES, RC_EPISODES_DROPPED, RC_FAULT_INDEX, RC_PEAKS, RC_PEAKS_DROPPED, RC_SAMPLES, RC_STATUS,
    SC_WINDOW, TRAJECTORY_FULL,
)


@njit(cache=True, **NO_REFCOUNT)
def fail(recordings, status, index, time_s, value):
    """Stop the run: remember what failed, where and when (the first fault only)."""
    if recordings.counts[RC_STATUS] == OK:
        recordings.counts[RC_STATUS] = status
        recordings.counts[RC_FAULT_INDEX] = index
        recordings.fault[FT_TIME] = time_s
        recordings.fault[FT_VALUE] = value


@njit(cache=True, **NO_REFCOUNT)
def dropped(recordings, count_slot, first_time_slot, time_s):
    """Count an event that a full buffer cannot keep; True where the run must
    stop instead (the caller has not allowed dropping: it grows the buffer)."""
    if recordings.counts[RC_DROP_WHEN_FULL] == 0:
        return True
    if recordings.counts[count_slot] == 0:
        recordings.fault[first_time_slot] = time_s
    recordings.counts[count_slot] += 1
    return False


@njit(cache=True, **NO_REFCOUNT)
def overlap_fault(recordings, c, n, delta, diameter, time_s):
    """Fail with what an overlap beyond integration.max_overlap_fraction means:
    grains that passed through each other, a grain in a wall, or too large an overlap."""
    if delta > diameter:
        fail(recordings, ORDER_VIOLATED, c, time_s, delta)
    elif c == 0 or c == n:
        fail(recordings, OUTSIDE_TUBE, c, time_s, delta)
    else:
        fail(recordings, OVERLAP_TOO_LARGE, c, time_s, delta)


@njit(cache=True, **NO_REFCOUNT)
def all_finite(recordings, x, v, time_s):
    """False (and fail) if a position or velocity is not finite: NaN passes no
    comparison, so the kernels' guards would never see it."""
    for i in range(x.shape[0]):
        if not (math.isfinite(x[i]) and math.isfinite(v[i])):
            fail(recordings, NOT_FINITE, i, time_s, x[i])
            return False
    return True


@njit(cache=True, **NO_REFCOUNT)
def stalled(recordings, moves, limit, period, time_s):
    """True (and fail) once ``moves`` moves in a row have left the time at time_s [s]:
    the integrator would spin there instead of returning."""
    if moves > limit:
        fail(recordings, NO_PROGRESS, period, time_s, moves)
        return True
    return False


@njit(cache=True, **NO_REFCOUNT)
def position_sum(x):
    """Sum of the grain positions [m]: gravity's potential is -m g times it."""
    total = 0.0
    for i in range(x.shape[0]):
        total += x[i]
    return total


@njit(cache=True, inline="always")
def open_period(flags, state, recordings, p, energy_J):
    """Period p's start, as both integrators keep it: the chain's energy [J] into the
    period's row (with F_ENERGY), and the sum of the positions [m] that gravity's
    work over the period is taken from (0.0 unless F_ENERGY and F_GRAVITY), returned
    for :func:`close_period`."""
    x_sum = 0.0
    if flags.energy:
        recordings.per_period[p, PA_ENERGY_START] = energy_J
        if flags.gravity:
            x_sum = position_sum(state.x)
    return x_sum


@njit(cache=True, inline="always")
def close_period(flags, chain, state, recordings, p, x_sum, time_s):
    """Period p's end at time_s [s]: gravity's work into the period's row (with
    F_ENERGY and F_GRAVITY), then the once-a-period finiteness check; False (and the
    run failed) if a position or velocity is not finite."""
    if flags.energy and flags.gravity:
        # the work of a constant force: m g times the displacement, exactly
        recordings.per_period[p, PA_GRAVITY_WORK] = chain.mass * chain.gravity * (position_sum(state.x) - x_sum)
    return all_finite(recordings, state.x, state.v, time_s)


@njit(cache=True, **NO_REFCOUNT)
def open_episode(cs, c, start_s, entry_speed):
    cs[c, CS_START] = start_s
    cs[c, CS_ENTRY_SPEED] = entry_speed
    cs[c, CS_PEAK_FORCE] = 0.0
    cs[c, CS_PEAK_TIME] = start_s
    cs[c, CS_MAX_OVERLAP] = 0.0


@njit(cache=True, **NO_REFCOUNT)
def follow_episode(cs, c, t, force, overlap):
    if force > cs[c, CS_PEAK_FORCE]:
        cs[c, CS_PEAK_FORCE] = force
        cs[c, CS_PEAK_TIME] = t
    if overlap > cs[c, CS_MAX_OVERLAP]:
        cs[c, CS_MAX_OVERLAP] = overlap


@njit(cache=True, **NO_REFCOUNT)
def close_episode(cs, c, end_s, exit_speed, record, recordings):
    """Write the finished episode of contact c (if recording) and mark it open."""
    cs[c, CS_PHASE] = PHASE_OPEN
    if not record:
        return
    episodes = recordings.episodes
    row = recordings.counts[RC_EPISODES]
    if row >= episodes.shape[0]:
        if dropped(recordings, RC_EPISODES_DROPPED, FT_FIRST_EPISODE_DROPPED, end_s):
            fail(recordings, EPISODES_FULL, c, end_s, row)
        return
    episodes[row, EP_CONTACT] = c
    episodes[row, EP_START] = cs[c, CS_START]
    episodes[row, EP_END] = end_s
    episodes[row, EP_PEAK_FORCE] = cs[c, CS_PEAK_FORCE]
    episodes[row, EP_PEAK_TIME] = cs[c, CS_PEAK_TIME]
    episodes[row, EP_ENTRY_SPEED] = cs[c, CS_ENTRY_SPEED]
    episodes[row, EP_EXIT_SPEED] = exit_speed
    episodes[row, EP_MAX_OVERLAP] = cs[c, CS_MAX_OVERLAP]
    recordings.counts[RC_EPISODES] = row + 1


@njit(cache=True, **NO_REFCOUNT)
def follow_wall_force(detectors, wall, t, force, drop_ratio, record, recordings):
    """Feed one wall-force sample to the peak detector of wall wall."""
    if detectors[wall, PS_TRACKING] > 0.0:
        if force > detectors[wall, PS_CAND_FORCE]:
            detectors[wall, PS_CAND_FORCE] = force
            detectors[wall, PS_CAND_TIME] = t
        elif force < drop_ratio * detectors[wall, PS_CAND_FORCE]:
            detectors[wall, PS_TRACKING] = 0.0
            detectors[wall, PS_VALLEY] = force
            if record:
                peaks = recordings.peaks
                row = recordings.counts[RC_PEAKS]
                if row >= peaks.shape[0]:
                    if dropped(recordings, RC_PEAKS_DROPPED, FT_FIRST_PEAK_DROPPED, detectors[wall, PS_CAND_TIME]):
                        fail(recordings, IMPACTS_FULL, wall, t, row)
                    return
                peaks[row, PK_WALL] = wall
                peaks[row, PK_TIME] = detectors[wall, PS_CAND_TIME]
                peaks[row, PK_FORCE] = detectors[wall, PS_CAND_FORCE]
                recordings.counts[RC_PEAKS] = row + 1
    else:
        if force < detectors[wall, PS_VALLEY]:
            detectors[wall, PS_VALLEY] = force
        elif force > 0.0 and drop_ratio * force > detectors[wall, PS_VALLEY]:
            detectors[wall, PS_TRACKING] = 1.0
            detectors[wall, PS_CAND_FORCE] = force
            detectors[wall, PS_CAND_TIME] = t


@njit(cache=True, inline="always")
def follow_walls(detectors, t, force_left, force_right, drop_ratio, record, recordings):
    """Feed both walls' forces [N] at t [s] to their peak detectors."""
    follow_wall_force(detectors, 0, t, force_left, drop_ratio, record, recordings)
    follow_wall_force(detectors, 1, t, force_right, drop_ratio, record, recordings)


@njit(cache=True, **NO_REFCOUNT)
def sample_due(state, t):
    return t >= state.scalars[KS_NEXT_SAMPLE]


@njit(cache=True, **NO_REFCOUNT)
def sample_row(recordings, t):
    """The trajectory row a sample at t [s] goes into, or -1 (and the run fails) if the
    buffer is full; the caller fills the row's grains and calls :func:`close_sample`."""
    s = recordings.counts[RC_SAMPLES]
    if s >= recordings.trajectory.shape[0]:
        fail(recordings, TRAJECTORY_FULL, 0, t, s)
        return -1
    return s


@njit(cache=True, **NO_REFCOUNT)
def close_sample(s, t, x_left, x_right, f_left, f_right, interval, state, recordings):
    """Complete row s (grains filled) with its time [s], the walls' positions [m] and
    forces [N], count it and schedule the next sample."""
    traj = recordings.trajectory
    n = state.x.shape[0]
    traj[s, 0] = t
    traj[s, 1 + 2 * n] = x_left
    traj[s, 2 + 2 * n] = x_right
    traj[s, 3 + 2 * n] = f_left
    traj[s, 4 + 2 * n] = f_right
    recordings.counts[RC_SAMPLES] = s + 1
    schedule_sample(state.scalars[KS_NEXT_SAMPLE] + interval, state, recordings.windows)


@njit(cache=True, **NO_REFCOUNT)
def skip_sample(interval, state, recordings):
    """Pass over the sample due now (it lies before the recording starts)."""
    schedule_sample(state.scalars[KS_NEXT_SAMPLE] + interval, state, recordings.windows)


@njit(cache=True, **NO_REFCOUNT)
def schedule_sample(candidate, state, windows):
    """Next sample time at or after ``candidate`` inside a window [s]; inf if none, and
    then window 0, as in a run that has none: the final state of a watched run is the
    unwatched run's (tests/test_observation.py)."""
    window = state.counters[SC_WINDOW]
    while window < windows.shape[0]:
        if candidate < windows[window, 0]:
            candidate = windows[window, 0]
        if candidate < windows[window, 1]:
            state.scalars[KS_NEXT_SAMPLE] = candidate
            state.counters[SC_WINDOW] = window
            return
        window += 1
    state.counters[SC_WINDOW] = 0
    state.scalars[KS_NEXT_SAMPLE] = math.inf
