"""Reference integrator: velocity Verlet at a fixed step, the paper's model exactly.

Arrays only (layouts and dimension legend in :mod:`granpipe.kernels.layout`).
Each effect and each recording is a compile-time flag: numba compiles one
variant per combination (``literally``) and prunes the disabled branches, so
a scene pays only for what it asks (benchmarks/bench_recording.py).

Overlap rates [m/s] for the compression/separation switch use the half-step
velocities, which are exactly (delta_{n+1} - delta_n) / dt for grain pairs:
the switch is then located to O(dt), which costs O((dt / tau)^2) in
restitution (tests/test_validation.py::test_wall_collision_matches_hertz).

Switch rules (params[P_SWITCH], :class:`granpipe.scene.Contact`): the ramp
is stateless, eta = (1 + eta_sep)/2 + (1 - eta_sep)/2 clip(2 rate / w, -1, 1)
of the half-step rate (w = 0: the sign of the rate, eta = 1 at rate > 0,
eta_sep at rate < 0); the hysteresis keeps a per-contact phase.
"""

import math

from numba import literally, njit

from granpipe.kernels import recorders as rec
from granpipe.kernels.layout import (
    CN_STATUS, CN_STEP, CS_PHASE, CS_START, KS_DISSIPATION, KS_ELASTIC, KS_KINETIC, KS_POWER_LEFT,
    KS_POWER_RIGHT, NOT_FINITE, OK, ORDER_VIOLATED, OUTSIDE_TUBE, OVERLAP_TOO_LARGE, P_AMPLITUDE,
    P_DROP_RATIO, P_DT, P_END_TIME, P_ETA_SEP, P_FREQUENCY, P_GRAVITY, P_K_GRAIN, P_K_WALL, P_MASS, P_OMEGA,
    P_OVERLAP_LIMIT, P_RADIUS, P_RECORD_FROM, P_RELOAD_SPEED, P_SWITCH, P_SWITCH_WIDTH, P_TRAJ_INTERVAL, P_X_LEFT0,
    P_X_RIGHT0, PA_DISSIPATED, PA_DURATION, PA_ELASTIC_INT, PA_ENERGY_START, PA_KINETIC_INT,
    PA_WORK_LEFT, PA_WORK_RIGHT, PHASE_COMPRESSION, PHASE_OPEN, PHASE_SEPARATION, SWITCH_RAMP,
)


@njit(cache=True)
def run_verlet(dissipation, wall_motion, gravity, rec_energy, rec_impacts, rec_episodes,
               rec_trajectory, params, x, v, a, cs, ks, per, period_from, period_to,
               episodes, ps, peaks, windows, traj, cnt, ft):
    """Advance periods [period_from, period_to); see :func:`_verlet_periods`."""
    return _verlet_periods(literally(dissipation), literally(wall_motion), literally(gravity),
                           literally(rec_energy), literally(rec_impacts), literally(rec_episodes),
                           literally(rec_trajectory), params, x, v, a, cs, ks, per, period_from,
                           period_to, episodes, ps, peaks, windows, traj, cnt, ft)


@njit(cache=True, inline="always")
def _crossing_lag(delta, rate, dt):
    """How long ago [s] the overlap crossed zero, by linear interpolation, within one step."""
    if rate == 0.0:
        return dt
    lag = delta / rate
    return min(max(lag, 0.0), dt)


@njit(cache=True)
def _verlet_periods(dissipation, wall_motion, gravity, rec_energy, rec_impacts, rec_episodes,
                    rec_trajectory, params, x, v, a, cs, ks, per, period_from, period_to,
                    episodes, ps, peaks, windows, traj, cnt, ft):
    """Velocity Verlet over whole periods.

    x, v, a: float64[N] positions [m], velocities [m/s], accelerations [m/s^2]
    at step cnt[CN_STEP]; a must hold the forces of that state. cs: float64[C, NCS].
    Returns the status code (layout.OK or a fault, with details in cnt and ft).
    """
    n = x.shape[0]
    m = params[P_MASS]
    radius = params[P_RADIUS]
    diameter = 2.0 * radius
    k_grain = params[P_K_GRAIN]
    k_wall = params[P_K_WALL]
    eta_sep = params[P_ETA_SEP]
    reload = params[P_RELOAD_SPEED]
    ramp = params[P_SWITCH] == SWITCH_RAMP
    half_width = 0.5 * params[P_SWITCH_WIDTH]
    eta_mid = 0.5 * (1.0 + eta_sep)          # ramp: eta = eta_mid + eta_half * clip(rate / half_width)
    eta_half = 0.5 * (1.0 - eta_sep)
    amp = params[P_AMPLITUDE]
    om = params[P_OMEGA]
    x_left0 = params[P_X_LEFT0]
    x_right0 = params[P_X_RIGHT0]
    dt = params[P_DT]
    g = params[P_GRAVITY]
    overlap_limit = params[P_OVERLAP_LIMIT]
    period = 1.0 / params[P_FREQUENCY]
    drop = params[P_DROP_RATIO]
    interval = params[P_TRAJ_INTERVAL]
    record_from = params[P_RECORD_FROM]
    step_stop = int(round(params[P_END_TIME] / dt))
    half_dt = 0.5 * dt
    # Rotation of (sin, cos) by one step: exact up to rounding, resynchronised every period.
    rot_c = math.cos(om * dt)
    rot_s = math.sin(om * dt)
    half_c = math.cos(om * half_dt)
    half_s = math.sin(om * half_dt)

    force = cs[:, 0].copy()          # contact force magnitudes [N], c = 0..N
    elastic = cs[:, 0].copy()        # elastic (loading-curve) force k delta^1.5 [N]
    vh = x.copy()                    # half-step velocities [m/s]
    step = cnt[CN_STEP]

    for p in range(period_from, period_to):
        step_end = min(int(round((p + 1) * period / dt)), step_stop)
        t0 = step * dt
        sin_t = math.sin(om * t0)
        cos_t = math.cos(om * t0)
        if rec_energy:
            per[p, PA_ENERGY_START] = ks[KS_KINETIC] + ks[KS_ELASTIC]
        while step < step_end:
            t = (step + 1) * dt
            recording = t >= record_from
            # drift
            for i in range(n):
                vh[i] = v[i] + half_dt * a[i]
                x[i] += dt * vh[i]
            # walls at t and their velocity at t - dt/2
            if wall_motion:
                s_new = sin_t * rot_c + cos_t * rot_s
                cos_t = cos_t * rot_c - sin_t * rot_s
                sin_t = s_new
                x_left = x_left0 + amp * sin_t
                x_right = x_right0 + amp * sin_t
                v_wall_half = amp * om * (cos_t * half_c + sin_t * half_s)
            else:
                x_left = x_left0
                x_right = x_right0
                v_wall_half = 0.0
            # contacts
            elastic_energy = 0.0
            for c in range(n + 1):
                if c == 0:
                    delta = x_left + radius - x[0]
                    rate = v_wall_half - vh[0]
                    k = k_wall
                elif c == n:
                    delta = x[n - 1] + radius - x_right
                    rate = vh[n - 1] - v_wall_half
                    k = k_wall
                else:
                    delta = diameter - (x[c] - x[c - 1])
                    rate = vh[c - 1] - vh[c]
                    k = k_grain
                if delta > 0.0:
                    if delta > overlap_limit:
                        if delta > diameter:
                            rec.fail(cnt, ft, ORDER_VIOLATED, c, t, delta)
                        elif c == 0 or c == n:
                            rec.fail(cnt, ft, OUTSIDE_TUBE, c, t, delta)
                        else:
                            rec.fail(cnt, ft, OVERLAP_TOO_LARGE, c, t, delta)
                        cnt[CN_STEP] = step
                        return cnt[CN_STATUS]
                    f_el = k * delta * math.sqrt(delta)
                    phase = cs[c, CS_PHASE]
                    if phase == PHASE_OPEN:
                        phase = PHASE_COMPRESSION
                        if rec_episodes:
                            # the overlap crossed zero within the step: interpolate its start
                            rec.open_episode(cs, c, t - _crossing_lag(delta, rate, dt), rate)
                    if dissipation and ramp:
                        # continuous in the rate: no state, no step-dependent decision;
                        # the phase only records the sign of the rate
                        phase = PHASE_COMPRESSION if rate >= 0.0 else PHASE_SEPARATION
                        if half_width > 0.0:
                            sw = min(max(rate / half_width, -1.0), 1.0)
                        else:
                            sw = 1.0 if rate > 0.0 else (-1.0 if rate < 0.0 else 0.0)
                        force[c] = (eta_mid + eta_half * sw) * f_el
                    else:
                        if dissipation:
                            if phase == PHASE_COMPRESSION and rate < 0.0:
                                phase = PHASE_SEPARATION
                            elif phase == PHASE_SEPARATION and rate > reload:
                                phase = PHASE_COMPRESSION
                        if dissipation and phase == PHASE_SEPARATION:
                            force[c] = eta_sep * f_el
                        else:
                            force[c] = f_el
                    cs[c, CS_PHASE] = phase
                    elastic[c] = f_el
                    elastic_energy += 0.4 * f_el * delta
                    if rec_episodes:
                        rec.follow_episode(cs, c, t, force[c], delta)
                else:
                    if cs[c, CS_PHASE] != PHASE_OPEN:
                        if rec_episodes:
                            rec.close_episode(cs, c, t - _crossing_lag(delta, rate, dt), -rate,
                                              recording and cs[c, CS_START] >= record_from,
                                              episodes, cnt, ft)
                        else:
                            cs[c, CS_PHASE] = PHASE_OPEN
                    force[c] = 0.0
                    elastic[c] = 0.0
            # kick
            for i in range(n):
                a[i] = (force[i] - force[i + 1]) / m
                if gravity:
                    a[i] += g
                v[i] = vh[i] + half_dt * a[i]
            step += 1
            if rec_impacts:
                rec.follow_wall_force(ps, 0, t, force[0], drop, recording, peaks, cnt, ft)
                rec.follow_wall_force(ps, 1, t, force[n], drop, recording, peaks, cnt, ft)
            if rec_energy:
                kinetic = 0.0
                for i in range(n):
                    kinetic += v[i] * v[i]
                kinetic *= 0.5 * m
                v_wall = amp * om * cos_t if wall_motion else 0.0
                power_left = force[0] * v_wall
                power_right = -force[n] * v_wall
                dissipation_rate = 0.0
                # (F_el - F)(-rate), an exact identity of the recorded forces. With the ramp
                # it can be slightly negative inside the band while compressing (F < F_el
                # at rate > 0: the overlap grows against less than the elastic force);
                # the band's separating half more than makes up for it.
                if dissipation:
                    for c in range(n + 1):
                        if force[c] < elastic[c]:
                            if c == 0:
                                rate_full = v_wall - v[0]
                            elif c == n:
                                rate_full = v[n - 1] - v_wall
                            else:
                                rate_full = v[c - 1] - v[c]
                            dissipation_rate -= (elastic[c] - force[c]) * rate_full
                per[p, PA_KINETIC_INT] += half_dt * (ks[KS_KINETIC] + kinetic)
                per[p, PA_ELASTIC_INT] += half_dt * (ks[KS_ELASTIC] + elastic_energy)
                per[p, PA_WORK_LEFT] += half_dt * (ks[KS_POWER_LEFT] + power_left)
                per[p, PA_WORK_RIGHT] += half_dt * (ks[KS_POWER_RIGHT] + power_right)
                per[p, PA_DISSIPATED] += half_dt * (ks[KS_DISSIPATION] + dissipation_rate)
                per[p, PA_DURATION] += dt
                ks[KS_KINETIC] = kinetic
                ks[KS_ELASTIC] = elastic_energy
                ks[KS_POWER_LEFT] = power_left
                ks[KS_POWER_RIGHT] = power_right
                ks[KS_DISSIPATION] = dissipation_rate
            if rec_trajectory:
                if recording and rec.sample_due(ks, t):
                    rec.take_sample(t, x, v, x_left, x_right, force[0], force[n], traj, windows,
                                    interval, ks, cnt, ft)
            if cnt[CN_STATUS] != OK:
                cnt[CN_STEP] = step
                return cnt[CN_STATUS]
        # once a period: a non-finite state stops the run (NaN never passes a comparison above)
        for i in range(n):
            if not (math.isfinite(x[i]) and math.isfinite(v[i])):
                rec.fail(cnt, ft, NOT_FINITE, i, step * dt, x[i])
                cnt[CN_STEP] = step
                return cnt[CN_STATUS]
    cnt[CN_STEP] = step
    return OK
