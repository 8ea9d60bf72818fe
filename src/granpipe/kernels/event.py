"""Event-driven integrator: exact free flight, closed-form pair contacts, RKN4 clusters.

Arrays only (layouts and dimension legend in :mod:`granpipe.kernels.layout`,
the contact law in :mod:`granpipe.kernels.contact`); same arguments, flags,
recorders and status codes as :func:`granpipe.kernels.verlet.run_verlet`.
Continuous time lives in ``scalars[KS_TIME]``; ``counters[SC_STEP]`` counts
numerical steps, ``counters[SC_EVENTS]`` contact events (starts, switches,
ends, closed-form contacts).

Three regimes, chosen at every event:

* Free flight (no contact open): every grain moves exactly
  (:mod:`granpipe.kernels.flight`), up to the next contact or the horizon.
* Closed-form pair: an isolated grain-grain contact
  (:mod:`granpipe.kernels.pairs`).
* Clusters: every other contact is integrated with the 4th-order
  Runge-Kutta-Nystrom scheme (3 force evaluations per step), all grains not in
  a closed-form pair stepped together (free ones exactly). The step is the
  contact's closed-form duration at its entry speed (or its local period, if
  shorter) over ``contact_steps``; near the start and end of an overlap, where
  delta^1.5 is singular, steps are graded as (time from the end)^(5/8) down
  to tau contact_steps^-1.6, which restores 4th order: geometric grading left
  the errors at O(h^2.5-3) (tests/test_event.py::test_collisions_match_closed_form,
  granpipe.accuracy.collision_ladder).
  Starts (overlap 0), compression -> separation switches (rate 0), ends and
  reloads are located on the cubic Hermite interpolant of each step
  (:mod:`granpipe.kernels.locate`) and the step is retaken to the event, so
  eta changes exactly there.
* The ramp switch (contact.switch = "ramp", width w > 0): a contact is in
  compression (eta = 1) above the rate w/2, in separation (eta_sep) below
  -w/2, and in between in the band phase, where eta = eta(rate) is continuous;
  band entries (rate w/2 down, -w/2 up) and exits (BAND_MARGIN w beyond an
  edge) are located as events like the switch. A step with a contact in the
  band is classic RK4 on (x, v) (the force depends on the rate), limited by
  the band passage and the rate's relaxation constant (BAND_*). Closed-form
  pairs carry the ramp's leading-order corrections to the exit speed and the
  duration (:func:`ramp_collision_coefficients`) and are taken only when
  w / u <= 1 / contact_steps: there the energy ratio is exact to ~1e-10 and
  the duration to 5e-4 (w/u)^2 <= 5e-7 at 32 steps, within the integrated
  contacts' own error (their time integrals of kinetic and elastic energy
  keep the exact-law values, off by O(w/u) (1 - eta_sep)^2 of one contact's
  share). Slower pairs are integrated. Width 0 is the exact sign switch.

The driver (:func:`_event_periods`) is compiled without reference counting
(``NO_REFCOUNT``, see :mod:`granpipe.kernels`), and so is every array-taking
helper, either separately or inlined into the driver (``inline="always"``):
numba's atomic increments and decrements of every array argument cost more
than the step's arithmetic (over half the run time). Its scratch arrays are
allocated once per call by :func:`run_event`.

Energy integrals over a numerical step use the trapezoid rule with the
endpoint-derivative correction (O(h^4)); dissipation is exact,
(1 - eta) * 0.4 k (delta_0^2.5 - delta_1^2.5) over a separation step, and
the same quadrature of (F_el - F)(-rate) over a band step (negative while the
band compresses, F < F_el at rate > 0; positive net over a band passage).
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from granpipe.kernels import NO_REFCOUNT
from granpipe.kernels import contact as law
from granpipe.kernels import recorders as rec
from granpipe.kernels.chain import read_chain, read_flags, wall_offset
from granpipe.kernels.contact import ramp_collision_coefficients
from granpipe.kernels.flight import fly, next_contact
from granpipe.kernels.layout import (
    CS_ENTRY_SPEED, CS_MAX_OVERLAP, CS_PHASE, CS_START, KS_NEXT_SAMPLE, KS_TIME, OK, PA_DISSIPATED,
    PA_DURATION, PA_ELASTIC_INT, PA_ENERGY_START, PA_GRAVITY_WORK, PA_KINETIC_INT, PA_WORK_LEFT,
    PA_WORK_RIGHT, PHASE_BAND, PHASE_COMPRESSION, PHASE_OPEN, PHASE_SEPARATION, RC_STATUS, SC_EVENTS,
    SC_STEP,
)
from granpipe.kernels.locate import (
    EV_END, EV_NONE, EV_RELOAD, EV_START, EV_SWITCH, NOT_IN_STEP, contact_event,
)
from granpipe.kernels.pairs import no_pairs, open_pair, pair_window, release_pairs

__all__ = ["run_event", "ramp_collision_coefficients"]

# The wall is interpolated by a cubic over a numerical step: bounding the step
# by T / STEPS_PER_PERIOD_MIN keeps that error below 1e-9 of the amplitude.
STEPS_PER_PERIOD_MIN = 1000.0

# Near an end of the overlap (time s from it) the force ~ s^1.5 has a fourth
# derivative ~ s^-2.5, so an RKN4 step h there errs by ~ h^5 s^-2.5. Steps
# h = h_nom (s / s_g)^(5/8) inside the zone s < s_g = GRADE_ZONE tau make that
# error uniform, O(h_nom^4) in all, where geometric grading leaves O(h_nom^2.5).
GRADE_ZONE = 0.1
GRADE_POWER = 0.625

# Ramp switch (contact.switch = "ramp", width w > 0): inside the band
# |rate| <= w/2 the force depends on the rate, so a step there is classic RK4
# on (x, v) instead of RKN4, limited to w / (BAND_STEPS |relative acceleration|)
# (the band passage resolved) and to BAND_STIFF / lambda, lambda = (1 - eta_sep)
# F_el / (mu w) the rate's relaxation constant inside the band (RK4 stays
# accurate where the rate slides inside the band). A contact leaves the band
# only once the rate is BAND_MARGIN w beyond its edge (eta there is already 1
# or eta_sep, so that costs nothing), which keeps a located exit from
# re-entering at once.
BAND_STEPS = 4.0
BAND_STIFF = 0.5
BAND_MARGIN = 0.01

Stepping = namedtuple("Stepping", [
    "mu_grain", "mass_pair", "root_eta",
    "band",             # the ramp has a band (w > 0)
    "comp_exit",        # compression ends where the rate falls to this [m/s]: w/2, or 0
    "band_exit",        # a band contact leaves once the rate is beyond +-this [m/s]
    "reload",           # separation turns back above this rate [m/s]
    "ramp_c", "ramp_d",  # closed-form pairs under the ramp (ramp_collision_coefficients)
    "h_cap",            # longest step [s]
    "min_fraction",     # shortest step near a singular end, in units of the nominal step
    "amax", "v0",       # the wall's peak acceleration [m/s^2] and speed [m/s]
])
"""The event integrator's own constants, derived from the Chain once per call."""

Scratch = namedtuple("Scratch", [
    "force", "force_end",       # contact forces [N] at the step's start and end, float64[C]
    "d0", "r0", "d1", "r1",     # overlaps [m] and rates [m/s] at the step's start and end
    "entry_scale",              # elastic duration at each contact's entry speed [s]; -1: not yet
    "x0", "v_start", "k1",      # the step's start: positions, velocities, accelerations, float64[N]
    "k2", "k3", "k4", "xs", "vs", "v2", "v3",  # stages
    "x1", "v1", "acc_end",      # the step's end
])
"""Per-call work arrays. None carries information across a period boundary:
entry_scale caches a function of contacts[CS_ENTRY_SPEED] (recomputed bit for
bit after a restart), and k1 and the forces are recomputed at a call's start
from the state, as the last step computed them."""


@njit(cache=True)
def run_event(flags, params, state, recordings, period_from, period_to):
    """Advance periods [period_from, period_to); see :func:`_event_periods`.

    The flags are a runtime argument here, not ``literally`` as in the
    reference kernel: numba resolves a literal dispatch in Python on every call
    (about 15 ms), which would dominate a whole 1000-period event run in 100
    chunks, while the untaken branches cost under a few per cent of a step.
    """
    fl = read_flags(flags)
    k = read_chain(params, fl)
    n = state.x.shape[0]
    return _event_periods(fl, k, _stepping(k), state, recordings, _scratch(n), no_pairs(n),
                          period_from, period_to)


@njit(cache=True)
def _stepping(k):
    band = k.switch_width > 0.0
    # separation turns back into the band at its lower edge (ramp), or into compression
    # once the rate exceeds the reload speed (hysteresis, and the ramp at width 0: an
    # isolated collision never turns back, so it is the exact sign switch there, and the
    # guard keeps a contact whose rate the neighbours hold at 0 from an endless
    # sequence of ever shorter switches, which the exact law would ask for)
    reload = -k.half_width if band else k.reload_speed
    ramp_c, ramp_d = ramp_collision_coefficients(k.eta_sep) if band else (0.0, 0.0)
    amp = k.amplitude
    om = k.omega
    return Stepping(mu_grain=0.5 * k.mass, mass_pair=2.0 * k.mass, root_eta=math.sqrt(k.eta_sep),
                    band=band, comp_exit=k.half_width, band_exit=k.half_width + BAND_MARGIN * k.switch_width,
                    reload=reload, ramp_c=ramp_c, ramp_d=ramp_d, h_cap=k.period / STEPS_PER_PERIOD_MIN,
                    min_fraction=k.contact_steps ** -0.6, amax=amp * om * om, v0=amp * om)


@njit(cache=True)
def _scratch(n):
    c = np.zeros(n + 1)
    g = np.zeros(n)
    return Scratch(force=c.copy(), force_end=c.copy(), d0=c.copy(), r0=c.copy(), d1=c.copy(),
                   r1=c.copy(), entry_scale=np.full(n + 1, -1.0), x0=g.copy(), v_start=g.copy(),
                   k1=g.copy(), k2=g.copy(), k3=g.copy(), k4=g.copy(), xs=g.copy(), vs=g.copy(),
                   v2=g.copy(), v3=g.copy(), x1=g.copy(), v1=g.copy(), acc_end=g.copy())


@njit(cache=True, **NO_REFCOUNT)
def _event_periods(fl, k, e, state, recordings, w, pairs, period_from, period_to):
    """Event-driven integration over whole periods.

    state.x, .v: positions [m], velocities [m/s] at time scalars[KS_TIME];
    state.contacts holds the phase of each contact. Returns the status code
    (layout.OK or a fault, with details in recordings).

    A contact's phases and the events between them (``contact_event``; each
    located on the step's cubic, w the ramp's band width, 0 without the ramp):

    ===========  =======  ======================================  =============
    phase        event    when                                    next phase
    ===========  =======  ======================================  =============
    open         start    the overlap rises through 0             compression,
                                                                  band if the
                                                                  rate <= w/2,
                                                                  or a closed-
                                                                  form pair
    compression  switch   the rate falls to w/2 (0 without band)  band, or
                                                                  separation
    band         reload   the rate rises past w/2 + margin        compression
    band         switch   the rate falls past -(w/2 + margin)     separation
    separation   reload   the rate rises past -w/2 (band), or     band, or
                          past reload_speed (no band)             compression
    band, sep.   end      the overlap falls through 0             open
    ===========  =======  ======================================  =============
    """
    x, v, cs = state.x, state.v, state.contacts
    n = x.shape[0]
    per = recordings.per_period
    t = state.scalars[KS_TIME]
    # the walls at t, kept up to date: one sine per step where no wall is in contact
    w_off, w_vel, w_acc = wall_offset(t, k.amplitude, k.omega, fl.wall_motion)
    _accelerations(x, v, w_off, w_vel, cs, w.force, w.k1, k)
    x_sum = 0.0                      # positions summed at the period's start [m] (gravity work)

    for p in range(period_from, period_to):
        t_period_end = min((p + 1) * k.period, k.end_time)
        if fl.energy:
            per[p, PA_ENERGY_START] = _chain_energy(k, x, v, cs, w_off, w_vel)
            if fl.gravity:
                x_sum = rec.position_sum(x)
        while t < t_period_end:
            recording = t >= k.record_from
            horizon, cf_horizon = _horizons(fl, k, state, pairs, t, t_period_end)
            if _all_open(cs):
                # ---- free flight to the next contact, exactly ----
                t_new, event_c = next_contact(k, fl.wall_motion, x, v, pairs.grain, t, horizon)
                event_kind = EV_START if event_c >= 0 else EV_NONE
                event_target = PHASE_OPEN
                fly(k, fl.energy, x, v, w.k1, pairs.grain, t_new - t, per, p)
                w_off, w_vel, w_acc = wall_offset(t_new, k.amplitude, k.omega, fl.wall_motion)
            else:
                # ---- a step of every grain outside closed-form pairs, retaken to its first event ----
                t_new, h, event_c, event_kind, event_target, off1, vw1, aw1 = _step_to_first_event(
                    fl, k, e, state, w, pairs.grain, t, horizon, w_off, w_vel, w_acc)
                # energy integrals and recorders with the phases of the step
                _accelerations(w.x1, w.v1, off1, vw1, cs, w.force_end, w.acc_end, k)
                if not _within_overlap_limit(k, cs, w.d1, t_new, recordings):
                    state.scalars[KS_TIME] = t_new
                    return recordings.counts[RC_STATUS]
                if fl.energy:
                    _step_energy(k, e, w, cs, pairs.grain, h, w_vel, w_acc, vw1, aw1, per, p)
                _follow_step(fl, k, state, recordings, w, t_new, recording)
                _take_step(state, w)
                w_off, w_vel, w_acc = off1, vw1, aw1
            t = t_new
            if event_kind != EV_NONE:
                state.counters[SC_EVENTS] += 1
                _apply_event(fl, k, e, state, recordings, w, pairs, event_c, event_kind, event_target, t,
                             recording, cf_horizon, w_off, w_vel)
                _accelerations(x, v, w_off, w_vel, cs, w.force, w.k1, k)
            release_pairs(fl, k, e, state, recordings, pairs, w.k1, t, p)
            if fl.trajectory and t >= k.record_from and rec.sample_due(state, t):
                rec.take_sample(t, state, k.x_left0 + w_off, k.x_right0 + w_off, w.force[0], w.force[n],
                                k.sample_interval, recordings)
            if recordings.counts[RC_STATUS] != OK:
                state.scalars[KS_TIME] = t
                return recordings.counts[RC_STATUS]
        if fl.energy and fl.gravity:
            # the work of a constant force: m g times the displacement, exactly (no
            # closed-form pair is open at a period's start or end)
            per[p, PA_GRAVITY_WORK] = k.mass * k.gravity * (rec.position_sum(x) - x_sum)
        # once a period: a non-finite state stops the run
        if not rec.all_finite(recordings, x, v, t):
            state.scalars[KS_TIME] = t
            return recordings.counts[RC_STATUS]
    state.scalars[KS_TIME] = t
    for i in range(n):
        state.a[i] = w.k1[i]
    return OK


@njit(cache=True, inline="always")
def _horizons(fl, k, state, pairs, t, t_period_end):
    """(how far the next move may go, how far a closed-form pair starting now may
    last) [s]: the period's end or the next trajectory sample, and any open pair's end."""
    horizon = t_period_end
    if fl.trajectory and state.scalars[KS_NEXT_SAMPLE] < horizon:
        # samples wait for the recording to start, as in the reference kernel
        horizon = max(state.scalars[KS_NEXT_SAMPLE], k.record_from, t)
    cf_horizon = horizon
    for c in range(1, state.x.shape[0]):
        if pairs.end[c] < horizon:
            horizon = pairs.end[c]
    return horizon, cf_horizon


@njit(cache=True, inline="always")
def _step_to_first_event(fl, k, e, state, w, cf_grain, t, horizon, off, vw, aw):
    """One RKN4 (RK4 in the ramp's band) step from t towards the horizon, retaken to
    the first event inside it: (t_new, h, contact, event, next phase, the walls at
    t_new), the step's end in w (x1, v1, d1, r1)."""
    x, v, cs = state.x, state.v, state.contacts
    h, any_band = _step_size(k, e, w, cs, x, v, off, vw, aw)
    t_new = t + h if t + h < horizon else horizon
    h = t_new - t
    for i in range(x.shape[0]):
        w.x0[i] = x[i]
        w.v_start[i] = v[i]
    event_c = -1
    event_kind = EV_NONE
    event_target = PHASE_OPEN
    for attempt in range(2):
        if any_band:
            off1, vw1, aw1 = _rk4_step(k, fl.wall_motion, w, cs, cf_grain, t, h, t_new)
        else:
            off1, vw1, aw1 = _rkn4_step(k, fl.wall_motion, w, cs, cf_grain, t, h, t_new)
        state.counters[SC_STEP] += 1
        best, best_c, best_kind, best_target = _locate(fl, k, e, w, cs, cf_grain, h, off1, vw1,
                                                       attempt == 0)
        if best <= 1.0 and attempt == 0:
            event_c = best_c
            event_kind = best_kind
            event_target = best_target
            t_new = t + best * h
            h = t_new - t
            continue
        break
    return t_new, h, event_c, event_kind, event_target, off1, vw1, aw1


@njit(cache=True, inline="always")
def _take_step(state, w):
    """The step's end becomes the state: positions, velocities, accelerations, forces."""
    for i in range(state.x.shape[0]):
        state.x[i] = w.x1[i]
        state.v[i] = w.v1[i]
        w.k1[i] = w.acc_end[i]
    for c in range(w.force.shape[0]):
        w.force[c] = w.force_end[c]


@njit(cache=True, **NO_REFCOUNT)
def _accelerations(x, vel, off, vw, cs, force, acc, k):
    """Contact forces [N] of the non-open contacts and grain accelerations [m/s^2];
    off, vw are the walls' displacement [m] and velocity [m/s] at the time of x, vel;
    the velocities matter only in PHASE_BAND contacts (eta of the overlap rate)."""
    n = x.shape[0]
    f_left = 0.0
    for c in range(n + 1):
        f = 0.0
        phase = cs[c, CS_PHASE]
        if phase != PHASE_OPEN:
            # (the right wall's overlap in this order of operations, unlike law.overlap's)
            if c == 0:
                d = k.x_left0 + off + k.radius - x[0]
            elif c == n:
                d = x[n - 1] + k.radius - k.x_right0 - off
            else:
                d = k.diameter - (x[c] - x[c - 1])
            if d > 0.0:
                f = law.elastic_force(law.stiffness_of(c, n, k.k_grain, k.k_wall), d)
                if phase == PHASE_SEPARATION:
                    f *= k.eta_sep
                elif phase == PHASE_BAND:
                    f *= law.ramp_eta(law.closing_rate(c, n, vel, vw), k.eta_sep, k.half_width)
        force[c] = f
        # from the force just computed, not reloaded from force[]: a vectorised reload
        # of the scalar stores stalls on store forwarding
        if c > 0:
            acc[c - 1] = (f_left - f) / k.mass + k.gravity
        f_left = f


@njit(cache=True, inline="always")
def _all_open(cs):
    for c in range(cs.shape[0]):
        if cs[c, CS_PHASE] != PHASE_OPEN:
            return False
    return True


@njit(cache=True, inline="always")
def _chain_energy(k, x, v, cs, w_off, w_vel):
    """Kinetic plus stored elastic energy [J] of the chain."""
    n = x.shape[0]
    kinetic = 0.0
    for i in range(n):
        kinetic += v[i] * v[i]
    elastic = 0.0
    for c in range(n + 1):
        if cs[c, CS_PHASE] != PHASE_OPEN:
            dl, _ = law.overlap(c, n, x, v, k.radius, k.diameter, k.x_left0 + w_off, k.x_right0 + w_off,
                                w_vel)
            if dl > 0.0:
                elastic += law.stored_energy(law.stiffness_of(c, n, k.k_grain, k.k_wall), dl)
    return 0.5 * k.mass * kinetic + elastic


@njit(cache=True, inline="always")
def _step_size(k, e, w, cs, x, v, off, vw, aw):
    """(h [s], whether a contact is in the ramp's band) for a step from the state
    (x, v) at walls (off, vw, aw); stores every contact's overlap and rate in w.d0, w.r0."""
    n = x.shape[0]
    any_band = False
    h = e.h_cap
    for c in range(n + 1):
        dl, rt = law.overlap(c, n, x, v, k.radius, k.diameter, k.x_left0 + off, k.x_right0 + off, vw)
        w.d0[c] = dl
        w.r0[c] = rt
        if cs[c, CS_PHASE] == PHASE_OPEN:
            continue
        kc = law.stiffness_of(c, n, k.k_grain, k.k_wall)
        muc = law.reduced_mass_of(c, n, k.mass, e.mu_grain)
        speed = abs(rt)
        if speed <= cs[c, CS_ENTRY_SPEED]:
            # the closed-form duration at the entry speed, computed once per episode
            speed = cs[c, CS_ENTRY_SPEED]
            if w.entry_scale[c] < 0.0:
                w.entry_scale[c] = law.elastic_duration(kc, muc, speed)
            scale = w.entry_scale[c]
        else:
            scale = law.elastic_duration(kc, muc, speed)
        dpos = max(dl, 0.0)
        if dpos > 0.0:
            # four inverse local angular frequencies: the elastic duration at delta_max
            scale = min(scale, 4.0 / math.sqrt(law.stiffness(kc, dpos) / muc))
        hc = scale / k.contact_steps
        if rt != 0.0:
            # graded steps at the singular ends of the overlap (see GRADE_*)
            to_zero = dpos / abs(rt)
            if to_zero < GRADE_ZONE * scale:
                hc *= max(e.min_fraction, (to_zero / (GRADE_ZONE * scale)) ** GRADE_POWER)
        if cs[c, CS_PHASE] == PHASE_BAND:
            # resolve the band passage and the rate's relaxation inside it (BAND_*)
            any_band = True
            racc = abs(law.closing_rate(c, n, w.k1, aw))
            if racc > 0.0:
                hc = min(hc, k.switch_width / (BAND_STEPS * racc))
            lam = law.band_relaxation_rate(k.eta_sep, kc, dpos, k.switch_width, muc)
            if lam > 0.0:
                hc = min(hc, BAND_STIFF / lam)
        h = min(h, hc)
    return h, any_band


@njit(cache=True, inline="always")
def _rkn4_step(k, wall_motion, w, cs, cf_grain, t, h, t_new):
    """One RKN4 step of length h = t_new - t [s] from (w.x0, w.v_start, w.k1) to
    (w.x1, w.v1) for the grains outside closed-form pairs; returns the walls at t_new."""
    n = w.x0.shape[0]
    x0, v_start, k1, k2, k3, xs = w.x0, w.v_start, w.k1, w.k2, w.k3, w.xs
    for i in range(n):
        if cf_grain[i] < 0:
            xs[i] = x0[i] + 0.5 * h * v_start[i] + 0.125 * h * h * k1[i]
        else:
            xs[i] = x0[i]
    off_half = 0.0
    if cs[0, CS_PHASE] != PHASE_OPEN or cs[n, CS_PHASE] != PHASE_OPEN:
        off_half, _, _ = wall_offset(t + 0.5 * h, k.amplitude, k.omega, wall_motion)
    _accelerations(xs, v_start, off_half, 0.0, cs, w.force_end, k2, k)
    off1, vw1, aw1 = wall_offset(t_new, k.amplitude, k.omega, wall_motion)
    for i in range(n):
        if cf_grain[i] < 0:
            xs[i] = x0[i] + h * v_start[i] + 0.5 * h * h * k2[i]
    _accelerations(xs, v_start, off1, vw1, cs, w.force_end, k3, k)
    for i in range(n):
        if cf_grain[i] < 0:
            w.x1[i] = x0[i] + h * v_start[i] + h * h / 6.0 * (k1[i] + 2.0 * k2[i])
            w.v1[i] = v_start[i] + h / 6.0 * (k1[i] + 4.0 * k2[i] + k3[i])
        else:
            w.x1[i] = x0[i]
            w.v1[i] = v_start[i]
    return off1, vw1, aw1


@njit(cache=True, inline="always")
def _rk4_step(k, wall_motion, w, cs, cf_grain, t, h, t_new):
    """One classic RK4 step on (x, v), as :func:`_rkn4_step` (a contact in the ramp's
    band: the force depends on the rate)."""
    n = w.x0.shape[0]
    x0, v_start, k1, k2, k3, k4, xs, vs, v2, v3 = w.x0, w.v_start, w.k1, w.k2, w.k3, w.k4, w.xs, w.vs, w.v2, w.v3
    off_half, vw_half, _ = wall_offset(t + 0.5 * h, k.amplitude, k.omega, wall_motion)
    for i in range(n):
        if cf_grain[i] < 0:
            xs[i] = x0[i] + 0.5 * h * v_start[i]
            vs[i] = v_start[i] + 0.5 * h * k1[i]
        else:
            xs[i] = x0[i]
            vs[i] = v_start[i]
    _accelerations(xs, vs, off_half, vw_half, cs, w.force_end, k2, k)
    for i in range(n):
        v2[i] = vs[i]
        if cf_grain[i] < 0:
            xs[i] = x0[i] + 0.5 * h * v2[i]
            vs[i] = v_start[i] + 0.5 * h * k2[i]
    _accelerations(xs, vs, off_half, vw_half, cs, w.force_end, k3, k)
    off1, vw1, aw1 = wall_offset(t_new, k.amplitude, k.omega, wall_motion)
    for i in range(n):
        v3[i] = vs[i]
        if cf_grain[i] < 0:
            xs[i] = x0[i] + h * v3[i]
            vs[i] = v_start[i] + h * k3[i]
    _accelerations(xs, vs, off1, vw1, cs, w.force_end, k4, k)
    for i in range(n):
        if cf_grain[i] < 0:
            w.x1[i] = x0[i] + h / 6.0 * (v_start[i] + 2.0 * v2[i] + 2.0 * v3[i] + vs[i])
            w.v1[i] = v_start[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        else:
            w.x1[i] = x0[i]
            w.v1[i] = v_start[i]
    return off1, vw1, aw1


@njit(cache=True, inline="always")
def _locate(fl, k, e, w, cs, cf_grain, h, off1, vw1, search):
    """Overlaps and rates at the step's end into w.d1, w.r1 and, if ``search``, the
    step's first event: (th in [0, 1] or NOT_IN_STEP, contact, event, next phase).
    Contacts of closed-form pairs' grains are not searched."""
    n = w.x1.shape[0]
    best = NOT_IN_STEP
    best_c = -1
    best_kind = EV_NONE
    best_target = PHASE_OPEN
    for c in range(n + 1):
        dl, rt = law.overlap(c, n, w.x1, w.v1, k.radius, k.diameter, k.x_left0 + off1, k.x_right0 + off1,
                             vw1)
        w.d1[c] = dl
        w.r1[c] = rt
        if not search:
            continue
        if c > 0 and cf_grain[c - 1] >= 0:
            continue
        if c < n and cf_grain[c] >= 0:
            continue
        th, kind, target = contact_event(cs[c, CS_PHASE], w.d0[c], w.r0[c], dl, rt, h, fl.dissipation,
                                         e.band, e.comp_exit, e.band_exit, e.reload)
        if th < best:
            best = th
            best_c = c
            best_kind = kind
            best_target = target
    return best, best_c, best_kind, best_target


@njit(cache=True, inline="always")
def _within_overlap_limit(k, cs, d1, t, recordings):
    """False (and the run failed) if a contact's overlap passed integration.max_overlap_fraction."""
    n = d1.shape[0] - 1
    for c in range(n + 1):
        if cs[c, CS_PHASE] != PHASE_OPEN and d1[c] > k.overlap_limit:
            rec.overlap_fault(recordings, c, n, d1[c], k.diameter, t)
            return False
    return True


@njit(cache=True, inline="always")
def _step_energy(k, e, w, cs, cf_grain, h, vw, aw, vw1, aw1, per, p):
    """The step's energy integrals into period p: kinetic and elastic energy, wall
    work and dissipation; walls (vw, aw) at the start, (vw1, aw1) at the end."""
    n = w.x1.shape[0]
    v_start, v1, k1, acc_end, r0, r1 = w.v_start, w.v1, w.k1, w.acc_end, w.r0, w.r1
    ke_0 = 0.0
    ke_1 = 0.0
    dke_0 = 0.0
    dke_1 = 0.0
    for i in range(n):
        if cf_grain[i] < 0:
            ke_0 += v_start[i] * v_start[i]
            ke_1 += v1[i] * v1[i]
            dke_0 += v_start[i] * k1[i]
            dke_1 += v1[i] * acc_end[i]
    pe_0 = 0.0
    pe_1 = 0.0
    dpe_0 = 0.0
    dpe_1 = 0.0
    diss = 0.0
    work_left = 0.0
    work_right = 0.0
    for c in range(n + 1):
        phase = cs[c, CS_PHASE]
        if phase == PHASE_OPEN:
            continue
        kc = law.stiffness_of(c, n, k.k_grain, k.k_wall)
        da = max(w.d0[c], 0.0)
        db = max(w.d1[c], 0.0)
        pe_0 += law.stored_energy(kc, da)
        pe_1 += law.stored_energy(kc, db)
        dpe_0 += law.elastic_force(kc, da) * r0[c]
        dpe_1 += law.elastic_force(kc, db) * r1[c]
        eta_a, slope_a = law.eta_and_slope(phase, r0[c], k.eta_sep, k.half_width)
        eta_b, slope_b = law.eta_and_slope(phase, r1[c], k.eta_sep, k.half_width)
        # d eta / dt at both ends (nonzero only inside the ramp's band)
        deta_a = 0.0
        deta_b = 0.0
        if phase == PHASE_SEPARATION:
            diss += law.separation_dissipation(k.eta_sep, kc, da, db)
        elif phase == PHASE_BAND:
            # (F_el - F)(-rate) by the trapezoid with endpoint derivatives, O(h^5);
            # negative where the band compresses (F < F_el at rate > 0)
            racc_a = law.closing_rate(c, n, k1, aw)
            racc_b = law.closing_rate(c, n, acc_end, aw1)
            deta_a = slope_a * racc_a
            deta_b = slope_b * racc_b
            q_a, dq_a = law.band_dissipation_rate(eta_a, deta_a, kc, da, r0[c], racc_a)
            q_b, dq_b = law.band_dissipation_rate(eta_b, deta_b, kc, db, r1[c], racc_b)
            diss += 0.5 * h * (q_a + q_b) + h * h / 12.0 * (dq_a - dq_b)
        if c == 0 or c == n:
            # wall power F v_w and its derivative, at both ends
            f_a, df_a = law.force_and_rate(eta_a, deta_a, kc, da, r0[c])
            f_b, df_b = law.force_and_rate(eta_b, deta_b, kc, db, r1[c])
            p_a = f_a * vw
            p_b = f_b * vw1
            dp_a = df_a * vw + f_a * aw
            dp_b = df_b * vw1 + f_b * aw1
            work = 0.5 * h * (p_a + p_b) + h * h / 12.0 * (dp_a - dp_b)
            if c == 0:
                work_left += work
            else:
                work_right -= work
    per[p, PA_KINETIC_INT] += 0.5 * k.mass * (0.5 * h * (ke_0 + ke_1) + h * h / 6.0 * (dke_0 - dke_1))
    per[p, PA_ELASTIC_INT] += 0.5 * h * (pe_0 + pe_1) + h * h / 12.0 * (dpe_0 - dpe_1)
    per[p, PA_WORK_LEFT] += work_left
    per[p, PA_WORK_RIGHT] += work_right
    per[p, PA_DISSIPATED] += diss
    per[p, PA_DURATION] += h


@njit(cache=True, inline="always")
def _follow_step(fl, k, state, recordings, w, t, recording):
    """Feed the step's end (time t, forces w.force_end) to the episode and impact recorders."""
    cs = state.contacts
    n = cs.shape[0] - 1
    if fl.episodes:
        for c in range(n + 1):
            if cs[c, CS_PHASE] != PHASE_OPEN:
                rec.follow_episode(cs, c, t, w.force_end[c], w.d1[c])
    if fl.impacts:
        rec.follow_wall_force(state.detectors, 0, t, w.force_end[0], k.drop_ratio, recording, recordings)
        rec.follow_wall_force(state.detectors, 1, t, w.force_end[n], k.drop_ratio, recording, recordings)


@njit(cache=True, inline="always")
def _apply_event(fl, k, e, state, recordings, w, pairs, c, kind, target, t, recording, cf_horizon,
                 w_off, w_vel):
    """Contact c's event at t [s]: a start (integrated, or a closed-form pair if it
    qualifies), a switch or reload to phase ``target``, or an end."""
    x, v, cs = state.x, state.v, state.contacts
    n = x.shape[0]
    dl, rt = law.overlap(c, n, x, v, k.radius, k.diameter, k.x_left0 + w_off, k.x_right0 + w_off, w_vel)
    if kind == EV_START:
        tau = -1.0
        # under the ramp, only pairs fast enough for the leading-order corrections
        if k.closed_form and 0 < c < n and rt > 0.0 and k.switch_width * k.contact_steps <= rt:
            tau = pair_window(c, t, rt, cf_horizon, x, v, cs, pairs.grain, k, e, fl.wall_motion)
        if tau > 0.0:
            open_pair(c, t, tau, rt, x, v, pairs, k, e)
        else:
            # a slow start (grazing, touching) begins inside the ramp's band
            cs[c, CS_PHASE] = PHASE_BAND if e.band and rt <= k.half_width else PHASE_COMPRESSION
            w.entry_scale[c] = -1.0
            if fl.episodes:
                rec.open_episode(cs, c, t, rt)
            else:
                cs[c, CS_ENTRY_SPEED] = rt
    elif kind == EV_SWITCH or kind == EV_RELOAD:
        cs[c, CS_PHASE] = target
    elif kind == EV_END:
        if fl.episodes:
            # a contact that only touched (no overlap) is no episode, as in the reference
            rec.close_episode(cs, c, t, -rt, recording and cs[c, CS_START] >= k.record_from
                              and cs[c, CS_MAX_OVERLAP] > 0.0, recordings)
        else:
            cs[c, CS_PHASE] = PHASE_OPEN
