"""Reference integrator: velocity Verlet at a fixed step, the paper's model exactly.

Arrays only (layouts and dimension legend in :mod:`granpipe.kernels.layout`;
the contact law in :mod:`granpipe.kernels.contact`). The flags are a
compile-time constant (``literally``): numba compiles one variant per
combination and folds the disabled branches away, so a scene pays only for
what it asks (benchmarks/bench_recording.py).

Overlap rates [m/s] for the compression/separation switch use the half-step
velocities, which are exactly (delta_{n+1} - delta_n) / dt for grain pairs:
the switch is then located to O(dt), which costs O((dt / tau)^2) in
restitution (tests/test_validation.py::test_collision_matches_hertz).

Switch rules (params[P_SWITCH], :class:`granpipe.scene.Contact`): the ramp
is stateless, eta = (1 + eta_sep)/2 + (1 - eta_sep)/2 clip(2 rate / w, -1, 1)
of the half-step rate (w = 0: the sign of the rate, eta = 1 at rate > 0,
eta_sep at rate < 0); the hysteresis keeps a per-contact phase.

At a period boundary the state is the KernelState: the scratch arrays (forces,
half-step velocities) are recomputed by every step before they are read, and
the wall's (sin, cos) is resynchronised from the step counter.
"""

import math

import numpy as np
from numba import literally

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels import contact as law
from granpipe.kernels import recorders as rec
from granpipe.kernels.chain import read_chain, read_flags
from granpipe.kernels.layout import (
    CS_PHASE, CS_START, KS_DISSIPATION, KS_ELASTIC, KS_KINETIC, KS_POWER_LEFT, KS_POWER_RIGHT, OK,
    PA_DISSIPATED, PA_DURATION, PA_ELASTIC_INT, PA_KINETIC_INT, PA_WORK_LEFT, PA_WORK_RIGHT, PHASE_COMPRESSION,
    PHASE_OPEN, PHASE_SEPARATION, RC_STATUS, SC_STEP,
)


@njit(cache=True)
def run_verlet(flag_bits, params, state, recordings, period_from, period_to):
    """Advance periods [period_from, period_to); see :func:`_verlet_periods`."""
    n = state.x.shape[0]
    force = np.zeros(n + 1)          # contact force magnitudes [N], c = 0..N
    elastic = np.zeros(n + 1)        # elastic (loading-curve) force k delta^1.5 [N]
    vh = np.zeros(n)                 # half-step velocities [m/s]
    return _verlet_periods(literally(flag_bits), params, state, recordings, force, elastic, vh,
                           period_from, period_to)


@njit(cache=True, inline="always")
def _crossing_lag(delta, rate, dt):
    """How long ago [s] the overlap crossed zero, by linear interpolation, within one step."""
    if rate == 0.0:
        return dt
    lag = delta / rate
    return min(max(lag, 0.0), dt)


@njit(cache=True, **NO_REFCOUNT)
def _sample(chain, state, recordings, t, x_left, x_right, f_left, f_right):
    """The trajectory row of the state at step time t [s], the walls at x_left,
    x_right [m] pushing with f_left, f_right [N]; as the event driver's samples, a
    row from rec.sample_row closed by rec.close_sample."""
    s = rec.sample_row(recordings, t)
    if s < 0:
        return
    x, v, traj = state.x, state.v, recordings.trajectory
    n = x.shape[0]
    for i in range(n):
        traj[s, 1 + i] = x[i]
        traj[s, 1 + n + i] = v[i]
    rec.close_sample(s, t, x_left, x_right, f_left, f_right, chain.sample_interval, state, recordings)


@njit(cache=True, **NO_REFCOUNT)
def _verlet_periods(flag_bits, params, state, recordings, force, elastic, vh, period_from, period_to):
    """Velocity Verlet over whole periods.

    state.x, .v, .a: positions [m], velocities [m/s], accelerations [m/s^2] at
    step counters[SC_STEP]; a must hold the forces of that state.
    Returns the status code (layout.OK or a fault, with details in recordings).
    Unlike the event integrator it needs no progress guard: every pass of its loop
    advances the integer step, and time is step dt. Observation never steers it:
    the recorders read the state after each step (tests/test_observation.py).
    """
    flags = read_flags(flag_bits)
    chain = read_chain(params, flags)
    x, v, a = state.x, state.v, state.a
    n = x.shape[0]
    dt = chain.dt
    half_dt = 0.5 * dt
    om = chain.omega
    step_stop = int(round(chain.end_time / dt))
    # Rotation of (sin, cos) by one step: exact up to rounding, resynchronised every period.
    rot_c = math.cos(om * dt)
    rot_s = math.sin(om * dt)
    half_c = math.cos(om * half_dt)
    half_s = math.sin(om * half_dt)
    step = state.counters[SC_STEP]
    x_sum = 0.0                      # positions summed at the period's start [m] (gravity work)

    for p in range(period_from, period_to):
        step_end = min(int(round((p + 1) * chain.period / dt)), step_stop)
        t0 = step * dt
        sin_t = math.sin(om * t0)
        cos_t = math.cos(om * t0)
        # the energy at the period's start: the last step's trapezoid values
        x_sum = rec.open_period(flags, state, recordings, p, state.scalars[KS_KINETIC] + state.scalars[KS_ELASTIC])
        while step < step_end:
            t = (step + 1) * dt
            recording = t >= chain.record_from
            # drift
            for i in range(n):
                vh[i] = v[i] + half_dt * a[i]
                x[i] += dt * vh[i]
            # walls at t and their velocity at t - dt/2
            if flags.wall_motion:
                s_new = sin_t * rot_c + cos_t * rot_s
                cos_t = cos_t * rot_c - sin_t * rot_s
                sin_t = s_new
                x_left = chain.x_left0 + chain.amplitude * sin_t
                x_right = chain.x_right0 + chain.amplitude * sin_t
                v_wall_half = chain.amplitude * om * (cos_t * half_c + sin_t * half_s)
            else:
                x_left = chain.x_left0
                x_right = chain.x_right0
                v_wall_half = 0.0
            elastic_energy, within_limit = _contact_forces(flags, chain, t, recording, state, vh, x_left, x_right,
                                                           v_wall_half, force, elastic, recordings)
            if not within_limit:
                state.counters[SC_STEP] = step
                return recordings.counts[RC_STATUS]
            # kick
            for i in range(n):
                a[i] = (force[i] - force[i + 1]) / chain.mass
                if flags.gravity:
                    a[i] += chain.gravity
                v[i] = vh[i] + half_dt * a[i]
            step += 1
            if flags.impacts:
                rec.follow_walls(state.detectors, t, force[0], force[n], chain.drop_ratio, recording, recordings)
            if flags.energy:
                v_wall = chain.amplitude * om * cos_t if flags.wall_motion else 0.0
                _step_energy(flags, chain, state, recordings, p, v_wall, force, elastic, elastic_energy, half_dt)
            if flags.trajectory:
                if recording and rec.sample_due(state, t):
                    _sample(chain, state, recordings, t, x_left, x_right, force[0], force[n])
            if recordings.counts[RC_STATUS] != OK:
                state.counters[SC_STEP] = step
                return recordings.counts[RC_STATUS]
        # gravity's work from the positions alone; a non-finite state stops the run
        if not rec.close_period(flags, chain, state, recordings, p, x_sum, step * dt):
            state.counters[SC_STEP] = step
            return recordings.counts[RC_STATUS]
    state.counters[SC_STEP] = step
    return OK


@njit(cache=True, inline="always")
def _contact_forces(flags, chain, t, recording, state, vh, x_left, x_right, v_wall_half, force, elastic,
                    recordings):
    """Forces [N] of every contact at t [s] into force (F) and elastic (F_el), from the
    positions and the half-step velocities vh [m/s], walls at x_left, x_right [m] moving
    at v_wall_half [m/s]; returns the stored elastic energy [J] and False if an overlap
    beyond the limit failed the run."""
    x, cs = state.x, state.contacts
    n = x.shape[0]
    elastic_energy = 0.0
    for c in range(n + 1):
        delta, rate = law.overlap(c, n, x, vh, chain.radius, chain.diameter, x_left, x_right, v_wall_half)
        if delta > 0.0:
            if delta > chain.overlap_limit:
                rec.overlap_fault(recordings, c, n, delta, chain.diameter, t)
                return elastic_energy, False
            f_el = law.elastic_force(law.stiffness_of(c, n, chain.k_grain, chain.k_wall), delta)
            phase = cs[c, CS_PHASE]
            if phase == PHASE_OPEN:
                phase = PHASE_COMPRESSION
                if flags.episodes:
                    # the overlap crossed zero within the step: interpolate its start
                    rec.open_episode(cs, c, t - _crossing_lag(delta, rate, chain.dt), rate)
            if flags.dissipation and chain.ramp:
                # continuous in the rate: no state, no step-dependent decision;
                # the phase only records the sign of the rate
                phase = PHASE_COMPRESSION if rate >= 0.0 else PHASE_SEPARATION
                force[c] = law.ramp_eta(rate, chain.eta_sep, chain.half_width) * f_el
            else:
                if flags.dissipation:
                    phase = law.hysteresis_phase(phase, rate, chain.reload_speed)
                if flags.dissipation and phase == PHASE_SEPARATION:
                    force[c] = chain.eta_sep * f_el
                else:
                    force[c] = f_el
            cs[c, CS_PHASE] = phase
            elastic[c] = f_el
            elastic_energy += law.stored_energy_at(f_el, delta)
            if flags.episodes:
                rec.follow_episode(cs, c, t, force[c], delta)
        else:
            if cs[c, CS_PHASE] != PHASE_OPEN:
                if flags.episodes:
                    rec.close_episode(cs, c, t - _crossing_lag(delta, rate, chain.dt), -rate,
                                      recording and cs[c, CS_START] >= chain.record_from, recordings)
                else:
                    cs[c, CS_PHASE] = PHASE_OPEN
            force[c] = 0.0
            elastic[c] = 0.0
    return elastic_energy, True


@njit(cache=True, inline="always")
def _step_energy(flags, chain, state, recordings, p, v_wall, force, elastic, elastic_energy, half_dt):
    """Trapezoids of the step just taken into period p's integrals, walls moving at
    v_wall [m/s]; the step's end values become the next step's start values
    (state.scalars)."""
    v, scalars, per_period = state.v, state.scalars, recordings.per_period
    n = v.shape[0]
    kinetic = 0.0
    for i in range(n):
        kinetic += v[i] * v[i]
    kinetic *= 0.5 * chain.mass
    power_left = force[0] * v_wall
    power_right = -force[n] * v_wall
    dissipation_rate = 0.0
    # (F_el - F)(-rate), an exact identity of the recorded forces. With the ramp
    # it can be slightly negative inside the band while compressing (F < F_el
    # at rate > 0: the overlap grows against less than the elastic force);
    # the band's separating half more than makes up for it.
    if flags.dissipation:
        for c in range(n + 1):
            if force[c] < elastic[c]:
                dissipation_rate -= (elastic[c] - force[c]) * law.closing_rate(c, n, v, v_wall)
    per_period[p, PA_KINETIC_INT] += half_dt * (scalars[KS_KINETIC] + kinetic)
    per_period[p, PA_ELASTIC_INT] += half_dt * (scalars[KS_ELASTIC] + elastic_energy)
    per_period[p, PA_WORK_LEFT] += half_dt * (scalars[KS_POWER_LEFT] + power_left)
    per_period[p, PA_WORK_RIGHT] += half_dt * (scalars[KS_POWER_RIGHT] + power_right)
    per_period[p, PA_DISSIPATED] += half_dt * (scalars[KS_DISSIPATION] + dissipation_rate)
    per_period[p, PA_DURATION] += chain.dt
    scalars[KS_KINETIC] = kinetic
    scalars[KS_ELASTIC] = elastic_energy
    scalars[KS_POWER_LEFT] = power_left
    scalars[KS_POWER_RIGHT] = power_right
    scalars[KS_DISSIPATION] = dissipation_rate
