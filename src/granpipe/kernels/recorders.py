"""Recorders that every kernel calls per sample: O(1) memory per step.

Arrays in, arrays out, no I/O (layouts in :mod:`granpipe.kernels.layout`).
A full buffer sets a status code and the kernel stops: nothing is dropped.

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

from numba import njit
from numba.core.cpu import CPUTargetOptions

from granpipe.kernels.layout import (
    CN_EPISODES, CN_FAULT_INDEX, CN_PEAKS, CN_SAMPLES, CN_STATUS, CN_WINDOW, CS_ENTRY_SPEED,
    CS_MAX_OVERLAP, CS_PEAK_FORCE, CS_PEAK_TIME, CS_PHASE, CS_START, EP_CONTACT, EP_END,
    EP_ENTRY_SPEED, EP_EXIT_SPEED, EP_MAX_OVERLAP, EP_PEAK_FORCE, EP_PEAK_TIME, EP_START,
    EPISODES_FULL, FT_TIME, FT_VALUE, IMPACTS_FULL, KS_NEXT_SAMPLE, OK, PHASE_OPEN, PK_FORCE,
    PK_TIME, PK_WALL, PS_CAND_FORCE, PS_CAND_TIME, PS_TRACKING, PS_VALLEY, TRAJECTORY_FULL,
)


# Kernel helpers that take arrays are compiled without numba's reference
# counting (_nrt=False): otherwise every call, inlined or not, increfs and
# decrefs each array argument with an atomic instruction, which cost more than
# a step's arithmetic (two follow_wall_force calls a step took 70 of the
# reference kernel's 107 ns). They allocate nothing and keep no reference past
# the call, so the caller's references suffice; LLVM still inlines them.
# _nrt is numba's own, undocumented switch (numba 0.68 has it); a release
# without it compiles them with reference counting: slower, same results.
NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


@njit(cache=True, **NO_REFCOUNT)
def fail(cnt, ft, status, index, time_s, value):
    """Stop the run: remember what failed, where and when."""
    if cnt[CN_STATUS] == OK:
        cnt[CN_STATUS] = status
        cnt[CN_FAULT_INDEX] = index
        ft[FT_TIME] = time_s
        ft[FT_VALUE] = value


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
def close_episode(cs, c, end_s, exit_speed, record, episodes, cnt, ft):
    """Write the finished episode of contact c (if recording) and mark it open."""
    cs[c, CS_PHASE] = PHASE_OPEN
    if not record:
        return
    k = cnt[CN_EPISODES]
    if k >= episodes.shape[0]:
        fail(cnt, ft, EPISODES_FULL, c, end_s, k)
        return
    episodes[k, EP_CONTACT] = c
    episodes[k, EP_START] = cs[c, CS_START]
    episodes[k, EP_END] = end_s
    episodes[k, EP_PEAK_FORCE] = cs[c, CS_PEAK_FORCE]
    episodes[k, EP_PEAK_TIME] = cs[c, CS_PEAK_TIME]
    episodes[k, EP_ENTRY_SPEED] = cs[c, CS_ENTRY_SPEED]
    episodes[k, EP_EXIT_SPEED] = exit_speed
    episodes[k, EP_MAX_OVERLAP] = cs[c, CS_MAX_OVERLAP]
    cnt[CN_EPISODES] = k + 1


@njit(cache=True, **NO_REFCOUNT)
def follow_wall_force(ps, w, t, force, drop_ratio, record, peaks, cnt, ft):
    """Feed one wall-force sample to the peak detector of wall w."""
    if ps[w, PS_TRACKING] > 0.0:
        if force > ps[w, PS_CAND_FORCE]:
            ps[w, PS_CAND_FORCE] = force
            ps[w, PS_CAND_TIME] = t
        elif force < drop_ratio * ps[w, PS_CAND_FORCE]:
            ps[w, PS_TRACKING] = 0.0
            ps[w, PS_VALLEY] = force
            if record:
                k = cnt[CN_PEAKS]
                if k >= peaks.shape[0]:
                    fail(cnt, ft, IMPACTS_FULL, w, t, k)
                    return
                peaks[k, PK_WALL] = w
                peaks[k, PK_TIME] = ps[w, PS_CAND_TIME]
                peaks[k, PK_FORCE] = ps[w, PS_CAND_FORCE]
                cnt[CN_PEAKS] = k + 1
    else:
        if force < ps[w, PS_VALLEY]:
            ps[w, PS_VALLEY] = force
        elif force > 0.0 and drop_ratio * force > ps[w, PS_VALLEY]:
            ps[w, PS_TRACKING] = 1.0
            ps[w, PS_CAND_FORCE] = force
            ps[w, PS_CAND_TIME] = t


@njit(cache=True, **NO_REFCOUNT)
def sample_due(ks, t):
    return t >= ks[KS_NEXT_SAMPLE]


@njit(cache=True, **NO_REFCOUNT)
def take_sample(t, x, v, x_left, x_right, f_left, f_right, traj, windows, interval, ks, cnt, ft):
    """Store one trajectory row and schedule the next sample time."""
    s = cnt[CN_SAMPLES]
    if s >= traj.shape[0]:
        fail(cnt, ft, TRAJECTORY_FULL, 0, t, s)
        return
    n = x.shape[0]
    traj[s, 0] = t
    for i in range(n):
        traj[s, 1 + i] = x[i]
        traj[s, 1 + n + i] = v[i]
    traj[s, 1 + 2 * n] = x_left
    traj[s, 2 + 2 * n] = x_right
    traj[s, 3 + 2 * n] = f_left
    traj[s, 4 + 2 * n] = f_right
    cnt[CN_SAMPLES] = s + 1
    schedule_sample(ks[KS_NEXT_SAMPLE] + interval, windows, interval, ks, cnt)


@njit(cache=True, **NO_REFCOUNT)
def schedule_sample(candidate, windows, interval, ks, cnt):
    """Next sample time at or after ``candidate`` inside a window [s]; inf if none."""
    w = cnt[CN_WINDOW]
    while w < windows.shape[0]:
        if candidate < windows[w, 0]:
            candidate = windows[w, 0]
        if candidate < windows[w, 1]:
            ks[KS_NEXT_SAMPLE] = candidate
            cnt[CN_WINDOW] = w
            return
        w += 1
    cnt[CN_WINDOW] = w
    ks[KS_NEXT_SAMPLE] = math.inf
