"""Event-driven integrator: exact free flight, closed-form pair contacts, RKN4 clusters.

Arrays only (layouts and dimension legend in :mod:`granpipe.kernels.layout`,
the contact law in :mod:`granpipe.kernels.contact`); same arguments, flags,
recorders and status codes as :func:`granpipe.kernels.verlet.run_verlet`.
Continuous time lives in ``scalars[KS_TIME]``; ``counters[SC_STEP]`` counts
numerical steps, ``counters[SC_EVENTS]`` contact events (starts, switches,
ends, closed-form contacts).

Three regimes, side by side:

* Free flight: a grain in no closed contact moves exactly
  (:mod:`granpipe.kernels.flight`); the next contact among such grains and
  the walls is found in closed form, once after each event, and bounds every
  move.
* Closed-form pair: an isolated grain-grain contact
  (:mod:`granpipe.kernels.pairs`).
* Clusters: the grains of the other closed contacts, and their free
  neighbours, are stepped together by the 4th-order Runge-Kutta-Nystrom
  scheme (:mod:`granpipe.kernels.step`, :mod:`granpipe.kernels.cluster`),
  while the rest of the chain flies. Starts (overlap 0),
  compression -> separation switches (rate 0), ends and reloads of the
  watched contacts are located on the cubic Hermite interpolant of each step
  (:mod:`granpipe.kernels.locate`) and the step is retaken to the event, so
  eta changes exactly there.
* The ramp switch (contact.switch = "ramp", width w > 0): a contact is in
  compression (eta = 1) above the rate w/2, in separation (eta_sep) below
  -w/2, and in between in the band phase, where eta = eta(rate) is continuous;
  band entries (rate w/2 down, -w/2 up) and exits (BAND_MARGIN w beyond an
  edge) are located as events like the switch. A step with a contact in the
  band is classic RK4 on (x, v) (the force depends on the rate). Closed-form
  pairs carry the ramp's leading-order corrections to the exit speed and the
  duration (:func:`ramp_collision_coefficients`) and are taken only when
  w / u <= 1 / contact_steps: there the energy ratio is exact to ~1e-10 and
  the duration to 5e-4 (w/u)^2 <= 5e-7 at 32 steps, within the integrated
  contacts' own error (below 1e-6 at 32 steps:
  tests/test_event.py::test_collisions_match_closed_form). The only
  measurement behind both figures is the DOP853 comparison recorded in
  :func:`ramp_collision_coefficients` (C to 2e-8, duration residual
  -4.8e-4 (w/u)^2 tau), which no test reruns;
  tests/test_hard_cases.py::test_ramp_collision_energy_ratio checks that a
  closed-form pair's energy correction at w/u = 0.03 is within 1e-3 of
  C (w/u)^2, and no test checks a pair's duration under the ramp. The pairs'
  time integrals of kinetic and elastic energy keep the exact-law values, off
  by O(w/u) (1 - eta_sep)^2 of one contact's share (an estimate, untested).
  Slower pairs are integrated. Width 0 is the exact sign switch.

The driver (:func:`_event_periods`) is compiled without reference counting
(``NO_REFCOUNT``, see :mod:`granpipe.kernels.compiled`), and so is every array-taking
helper, either separately or inlined into the driver (``inline="always"``):
numba's atomic increments and decrements of every array argument cost more
than the step's arithmetic (over half the run time). Its scratch arrays are
allocated once per call by :func:`run_event`. Each period starts afresh from
the state: the walls' sine, the contacts' forces and the grains' roles are
recomputed there, so a run continued at a period boundary is bit-identical.

Observation never steers: trajectory samples are read off the moves
(:mod:`granpipe.kernels.samples`), so no flight, step or pair ends at one. A
progress guard stops the run (layout.NO_PROGRESS) once
``params[P_STALL_MOVES]`` moves in a row leave the time unchanged (or
CRAWL_MOVES_PER_STALL times as many advance it by almost nothing), rather
than spin (simulate.STALL_MOVES_PER_CONTACT says how the bound was chosen).
"""

import math
import sys
from collections import namedtuple

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels import contact as law
from granpipe.kernels import probes as pr
from granpipe.kernels import recorders as rec
from granpipe.kernels.chain import read_chain, read_flags
from granpipe.kernels.cluster import (
    SZ_CLOSED, SZ_STEPPED, accelerations, closed_forces, evaluate_all, evaluate_phase_change, gather, keep_end,
    new_cluster, new_contacts, watched_geometry,
)
from granpipe.kernels.contact import ramp_collision_coefficients
from granpipe.kernels.flight import fly, next_contact
from granpipe.kernels.layout import (
    CS_ENTRY_SPEED, CS_MAX_OVERLAP, CS_PHASE, CS_START, KS_NEXT_SAMPLE, KS_TIME, OK, PA_DURATION,
    PA_KINETIC_INT, PHASE_BAND, PHASE_COMPRESSION, PHASE_OPEN, RC_STATUS, SC_EVENTS, SC_STEP,
)
from granpipe.kernels.locate import EV_END, EV_NONE, EV_RELOAD, EV_START, EV_SWITCH, first_event
from granpipe.kernels.pairs import (
    NO_PAIR_GAP, NO_PAIR_HORIZON, NO_PAIR_NEIGHBOUR_CLOSED, NO_PAIR_NEIGHBOUR_PAIR, NO_PAIR_OVERLAP, no_pairs,
    open_pair, pair_window, release_pairs,
)
from granpipe.kernels.samples import samples_at_end, samples_in_move
from granpipe.kernels.step import (
    GRADE_FLOOR_POWER, new_stages, rk4_step, rkn4_step, step_energy, step_size, take_step,
)
from granpipe.kernels.walls import ROTATION_MAX, anchor, walls

__all__ = ["run_event", "ramp_collision_coefficients"]

# A numerical step is at most T / STEPS_PER_PERIOD_MIN. Over a step the wall's
# part of a wall contact's overlap, A sin(omega t), is interpolated by the
# step's Hermite cubic (kernels.locate), which errs by at most A (omega h)^4 / 384
# (Hermite's remainder): 4e-12 A at the longest step, below the 1e-9 A aimed
# at; and omega h stays within walls.ROTATION_MAX, the range the walls'
# rotation is exact to rounding over (tests/test_walls.py). Both are bounds,
# not measurements: no test measures the interpolation error, and nothing
# tuned 1000 (a longer cap would change results where it binds).
STEPS_PER_PERIOD_MIN = 1000.0
assert 2.0 * math.pi / STEPS_PER_PERIOD_MIN <= ROTATION_MAX

# A contact leaves the ramp's band only once the rate is BAND_MARGIN w beyond
# its edge (eta there is already 1 or eta_sep, so the force is the same),
# which keeps a located exit from re-entering at once. Chosen, not measured:
# no test sets 0.01 (the ramp's tests run with it:
# tests/test_hard_cases.py::test_ramp_collision_energy_ratio,
# ::test_touching_start_converges).
BAND_MARGIN = 0.01

# The progress guard also counts moves that advance the clock by less than
# this share of a period (or than a few units in the last place of the clock),
# and stops once CRAWL_MOVES_PER_STALL times the stall bound of them come in a
# row: a cascade of a contact ending and starting again at once advanced 1e-22
# to 1e-18 s a move and would have needed 1e12 moves to reach the period's end
# (tests/test_hard_cases.py::test_a_zeno_cascade_stops_with_an_error). Such
# cascades can also end by themselves: a jammed chain under gravity
# (N = 12, phi = 0.97, Gamma 0.3, sign switch) made 27,003 in a row and then
# went on (bound there: 832,000). Chosen, not tuned.
LEAST_PROGRESS_PERIODS = 1e-15
CRAWL_MOVES_PER_STALL = 1000
CLOCK_ROUNDING = 8.0 * sys.float_info.epsilon   # a few units in the last place of t


@njit(cache=True, inline="always")
def _least_progress_s(chain, t):
    return max(LEAST_PROGRESS_PERIODS * chain.period, CLOCK_ROUNDING * abs(t))


Stepping = namedtuple("Stepping", [
    "mu_grain_kg",      # reduced mass of two grains, m / 2
    "mass_pair_kg",     # mass of two grains, 2 m
    "root_eta",         # sqrt(eta_sep)
    "inv_mass",         # 1 / m [1/kg]
    "inv_steps",        # 1 / contact_steps
    "band",             # the ramp has a band (w > 0)
    "compression_exit_m_s",  # compression ends where the rate falls to this: w/2, or 0
    "band_exit_m_s",    # a band contact leaves once the rate is beyond +-this
    "reload_m_s",       # separation turns back above this rate
    "ramp_c", "ramp_d",  # closed-form pairs under the ramp (ramp_collision_coefficients)
    "step_max_s",       # longest step, T / STEPS_PER_PERIOD_MIN
    "min_fraction",     # shortest graded step, in units of the nominal step (step.GRADE_FLOOR_POWER)
    "wall_acc_max_m_s2", "wall_speed_max_m_s",  # the wall's peak acceleration A omega^2 and speed A omega
])
"""The event integrator's own constants, derived from the Chain once per call."""

Scratch = namedtuple("Scratch", [
    "cluster",          # the grains' roles, stepped grains, closed and watched contacts (kernels.cluster)
    "start", "end",     # the contacts at the step's start and end (cluster.Contacts)
    "stages",           # the step's grain arrays (step.Stages)
    "entry_duration_s",  # elastic duration at each contact's entry speed; -1: not yet
])
"""Per-call work arrays. None carries information across a period boundary:
entry_duration_s caches a function of contacts[CS_ENTRY_SPEED] (recomputed bit for
bit after a restart); the rest is recomputed from the state at every period's
start."""


@njit(cache=True)
def run_event(flag_bits, params, state, recordings, period_from, period_to):
    """Advance periods [period_from, period_to); see :func:`_event_periods`.

    The flags are a runtime argument here, not ``literally`` as in the
    reference kernel: numba resolves a literal dispatch in Python on every call
    (about 15 ms), which would dominate a whole 1000-period event run in 100
    chunks, while the untaken branches cost under a few per cent of a step.
    """
    flags = read_flags(flag_bits)
    chain = read_chain(params, flags)
    n = state.x.shape[0]
    return _event_periods(flags, chain, _stepping(chain), state, recordings, _scratch(n), no_pairs(n),
                          period_from, period_to)


@njit(cache=True)
def _stepping(chain):
    band = chain.switch_width > 0.0
    # separation turns back into the band at its lower edge (ramp), or into compression
    # once the rate exceeds the reload speed (hysteresis, and the ramp at width 0: an
    # isolated collision never turns back, so it is the exact sign switch there, and the
    # guard keeps a contact whose rate the neighbours hold at 0 from an endless
    # sequence of ever shorter switches, which the exact law would ask for)
    reload = -chain.half_width if band else chain.reload_speed
    ramp_c, ramp_d = ramp_collision_coefficients(chain.eta_sep) if band else (0.0, 0.0)
    amp = chain.amplitude
    om = chain.omega
    return Stepping(mu_grain_kg=0.5 * chain.mass, mass_pair_kg=2.0 * chain.mass,
                    root_eta=math.sqrt(chain.eta_sep), inv_mass=1.0 / chain.mass,
                    inv_steps=1.0 / chain.contact_steps, band=band, compression_exit_m_s=chain.half_width,
                    band_exit_m_s=chain.half_width + BAND_MARGIN * chain.switch_width, reload_m_s=reload,
                    ramp_c=ramp_c, ramp_d=ramp_d, step_max_s=chain.period / STEPS_PER_PERIOD_MIN,
                    min_fraction=chain.contact_steps ** GRADE_FLOOR_POWER, wall_acc_max_m_s2=amp * om * om,
                    wall_speed_max_m_s=amp * om)


@njit(cache=True)
def _scratch(n):
    entry_duration_s = new_contacts(n).overlap
    entry_duration_s[:] = -1.0
    return Scratch(cluster=new_cluster(n), start=new_contacts(n), end=new_contacts(n),
                   stages=new_stages(n), entry_duration_s=entry_duration_s)


@njit(cache=True, **NO_REFCOUNT)
def _event_periods(flags, chain, stepping, state, recordings, scratch, pairs, period_from, period_to):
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
    x, v = state.x, state.v
    n = x.shape[0]
    per_period = recordings.per_period
    cluster = scratch.cluster
    t = state.scalars[KS_TIME]
    x_sum = 0.0                      # positions summed at the period's start [m] (gravity work)
    stalled = 0                      # moves in a row that left t unchanged (the progress guard)
    crawled = 0                      # moves in a row that advanced t by almost nothing (the same)

    for p in range(period_from, period_to):
        t_period_end = min((p + 1) * chain.period, chain.end_time)
        # (sin, cos) of omega t, kept up to date: exact here and at events and flights
        sin_t, cos_t = anchor(t, chain.omega, flags.wall_motion)
        _restart(chain, stepping, state, scratch, pairs, sin_t, cos_t)
        t_free, c_free = next_contact(chain, flags.wall_motion, x, v, cluster.role, t, t_period_end)
        energy_J = _chain_energy(chain, x, v, scratch.start) if flags.energy else 0.0
        x_sum = rec.open_period(flags, state, recordings, p, energy_J)
        while t < t_period_end:
            t_loop = pr.tic()
            recording = t >= chain.record_from
            horizon, cf_horizon = _horizons(pairs, t_period_end)
            limit = min(horizon, t_free)
            t_part = pr.tic()
            if cluster.sizes[SZ_STEPPED] == 0 or t_free <= t:
                # ---- free flight to the next contact among flying grains, exactly ----
                t_new = max(limit, t)
                event_kind = EV_NONE
                event_c = -1
                event_target = PHASE_OPEN
                if flags.trajectory and state.scalars[KS_NEXT_SAMPLE] < t_new:
                    samples_in_move(flags, chain, stepping, state, recordings, cluster.role, pairs, scratch.stages,
                                    t, t_new, 0.0, False)
                ke_int = fly(chain, x, v, scratch.stages.acc, cluster.role, t_new - t)
                if flags.energy:
                    per_period[p, PA_KINETIC_INT] += ke_int
                    per_period[p, PA_DURATION] += t_new - t
                sin_t, cos_t = anchor(t_new, chain.omega, flags.wall_motion)
                pr.count(pr.C_FLIGHTS, 1)
                t_part = pr.toc(pr.P_FLIGHT, t_part)
            else:
                # ---- a step of the clusters, retaken to its first event; the rest flies ----
                t_new, h, event_c, event_kind, event_target, sin1, cos1 = _step_to_first_event(
                    flags, chain, stepping, state, scratch, t, limit, sin_t, cos_t)
                if flags.trajectory and state.scalars[KS_NEXT_SAMPLE] < t_new:
                    _sample_step(flags, chain, stepping, state, recordings, scratch, pairs, t, t_new, h)
                if not _advance_step(flags, chain, stepping, state, recordings, scratch, t_new, h, sin_t, cos_t,
                                     sin1, cos1, recording, p):
                    state.scalars[KS_TIME] = t_new
                    return recordings.counts[RC_STATUS]
                sin_t, cos_t = sin1, cos1
                t_part = pr.tic()
            refresh = t_new == t_free    # the flights' next contact is reached
            stalled = stalled + 1 if t_new <= t else 0
            crawled = crawled + 1 if t_new - t <= _least_progress_s(chain, t) else 0
            if rec.stalled(recordings, stalled, chain.stall_moves, p, t) or \
                    rec.stalled(recordings, crawled, CRAWL_MOVES_PER_STALL * chain.stall_moves, p, t):
                state.scalars[KS_TIME] = t
                return recordings.counts[RC_STATUS]
            if refresh and event_kind == EV_NONE and c_free >= 0:
                event_c = c_free
                event_kind = EV_START
            t = t_new
            if event_kind != EV_NONE:
                state.counters[SC_EVENTS] += 1
                sin_t, cos_t = anchor(t, chain.omega, flags.wall_motion)
                off, vw, _ = walls(sin_t, cos_t, chain.amplitude, chain.omega)
                _apply_event(flags, chain, stepping, state, recordings, scratch, pairs, event_c, event_kind,
                             event_target, t, recording, cf_horizon, off, vw)
                refresh = True
                t_part = pr.toc(pr.P_EVENTS, t_part)
            released = release_pairs(flags, chain, stepping, state, recordings, pairs, t, p)
            t_part = pr.toc(pr.P_PAIRS_RELEASE, t_part)
            if released or refresh:
                if not released and (event_kind == EV_SWITCH or event_kind == EV_RELOAD):
                    _restart_phase_change(chain, stepping, state, scratch, event_c, sin_t, cos_t)
                else:
                    _restart(chain, stepping, state, scratch, pairs, sin_t, cos_t)
                t_part = pr.toc(pr.P_RESTART, t_part)
                t_free, c_free = next_contact(chain, flags.wall_motion, x, v, cluster.role, t, t_period_end)
                pr.toc(pr.P_NEXT_CONTACT, t_part)
            if recordings.counts[RC_STATUS] != OK:
                state.scalars[KS_TIME] = t
                return recordings.counts[RC_STATUS]
            pr.toc(pr.P_LOOP, t_loop)
        # gravity's work from the positions alone (no closed-form pair is open at a
        # period's start or end); a non-finite state stops the run
        if not rec.close_period(flags, chain, state, recordings, p, x_sum, t):
            state.scalars[KS_TIME] = t
            return recordings.counts[RC_STATUS]
    state.scalars[KS_TIME] = t
    for i in range(n):
        state.a[i] = scratch.stages.acc[i]
    if flags.trajectory:
        samples_at_end(flags, chain, stepping, state, recordings, cluster.role, pairs, scratch.stages, t)
    return recordings.counts[RC_STATUS]


@njit(cache=True, inline="always")
def _horizons(pairs, t_period_end):
    """(how far the next move may go, how far a closed-form pair starting now may
    last) [s]: the period's end and any open pair's end; the period's end. Trajectory
    samples bound nothing: they are read off the moves (kernels.samples)."""
    return min(t_period_end, pairs.soonest[0]), t_period_end


@njit(cache=True, inline="always")
def _sample_step(flags, chain, stepping, state, recordings, scratch, pairs, t, t_new, h):
    """The trajectory samples due in [t, t_new) of the step just taken (scratch.stages,
    scratch.end): its end's forces and accelerations first, as _advance_step computes them
    next from the same values."""
    closed_forces(chain, state.contacts, scratch.cluster, scratch.end)
    accelerations(scratch.cluster, scratch.end.force, scratch.stages.acc_end, stepping.inv_mass, chain.gravity)
    samples_in_move(flags, chain, stepping, state, recordings, scratch.cluster.role, pairs, scratch.stages,
                    t, t_new, h, True)


@njit(cache=True, inline="always")
def _restart(chain, stepping, state, scratch, pairs, sin_t, cos_t):
    """Roles and lists of the cluster, every contact's force and every grain's
    acceleration, from the state and the walls at (sin_t, cos_t)."""
    off, vw, _ = walls(sin_t, cos_t, chain.amplitude, chain.omega)
    gather(state.contacts, pairs.grain, scratch.cluster)
    evaluate_all(chain, state, off, vw, scratch.start, scratch.end, scratch.stages.acc, stepping.inv_mass)


@njit(cache=True, inline="always")
def _restart_phase_change(chain, stepping, state, scratch, c, sin_t, cos_t):
    """:func:`_restart` after contact c only changed phase, for what that changed
    (cluster.evaluate_phase_change): a third of the restarts at N = 5, f = 50 Hz."""
    off, vw, _ = walls(sin_t, cos_t, chain.amplitude, chain.omega)
    evaluate_phase_change(chain, state, off, vw, scratch.start, scratch.end, scratch.stages.acc, stepping.inv_mass,
                          c)


@njit(cache=True, inline="always")
def _step_to_first_event(flags, chain, stepping, state, scratch, t, limit, sin0, cos0):
    """One RKN4 (RK4 in the ramp's band) step of the stepped grains from t towards
    ``limit``, retaken to the first event of a watched contact inside it: (t_new, h,
    contact, event, next phase, (sin, cos) of omega t_new); the step's end in
    scratch.stages (x1, v1) and the watched contacts' overlaps and rates in scratch.end."""
    cs = state.contacts
    cluster = scratch.cluster
    t_part = pr.tic()
    _, _, aw = walls(sin0, cos0, chain.amplitude, chain.omega)
    h, any_band = step_size(chain, stepping, state, scratch, aw)
    t_part = pr.toc(pr.P_STEP_SIZE, t_part)
    if pr.PROFILE:
        n_closed = cluster.sizes[SZ_CLOSED]
        pr.count(pr.C_STEPS_1 if n_closed == 1 else (pr.C_STEPS_2 if n_closed == 2 else pr.C_STEPS_3), 1)
        pr.count(pr.C_STEPPED_GRAINS, cluster.sizes[SZ_STEPPED])
        pr.count(pr.C_BAND, 1 if any_band else 0)
    t_new = t + h if t + h < limit else limit
    h = t_new - t
    event_c = -1
    event_kind = EV_NONE
    event_target = PHASE_OPEN
    for attempt in range(2):
        if any_band:
            sin1, cos1 = rk4_step(chain, stepping, state, scratch, sin0, cos0, h)
        else:
            sin1, cos1 = rkn4_step(chain, stepping, state, scratch, sin0, cos0, h)
        state.counters[SC_STEP] += 1
        t_part = pr.toc(pr.P_STEPPING, t_part)
        off1, vw1, _ = walls(sin1, cos1, chain.amplitude, chain.omega)
        watched_geometry(chain, cluster, scratch.stages.x1, scratch.stages.v1, off1, vw1, scratch.end)
        if attempt == 1:
            t_part = pr.toc(pr.P_LOCATE, t_part)
            break
        best, best_c, best_kind, best_target = first_event(cs, cluster, scratch.start, scratch.end, h,
                                                           flags.dissipation, stepping)
        t_part = pr.toc(pr.P_LOCATE, t_part)
        if best > 1.0:
            break
        pr.count(pr.C_RETAKEN, 1)
        event_c = best_c
        event_kind = best_kind
        event_target = best_target
        t_new = t + best * h
        h = t_new - t
    return t_new, h, event_c, event_kind, event_target, sin1, cos1


@njit(cache=True, inline="always")
def _advance_step(flags, chain, stepping, state, recordings, scratch, t_new, h, sin0, cos0, sin1, cos1,
                  recording, p):
    """The step's end becomes the state: forces and accelerations there, the overlap
    guard, energy integrals and recorders with the phases of the step, the stepped
    grains moved and the others flown. False if the overlap guard stopped the run."""
    cs = state.contacts
    cluster, stages = scratch.cluster, scratch.stages
    t_part = pr.tic()
    closed_forces(chain, cs, cluster, scratch.end)
    accelerations(cluster, scratch.end.force, stages.acc_end, stepping.inv_mass, chain.gravity)
    if not _within_overlap_limit(chain, cs, cluster, scratch.end, t_new, recordings):
        return False
    t_part = pr.toc(pr.P_STEP_END, t_part)
    if flags.energy:
        _, vw, aw = walls(sin0, cos0, chain.amplitude, chain.omega)
        _, vw1, aw1 = walls(sin1, cos1, chain.amplitude, chain.omega)
        step_energy(chain, state, scratch, h, vw, aw, vw1, aw1, recordings.per_period, p)
    t_part = pr.toc(pr.P_ENERGY, t_part)
    _follow_step(flags, chain, state, recordings, scratch, t_new, recording)
    t_part = pr.toc(pr.P_RECORDERS, t_part)
    take_step(cluster, stages, state.x, state.v)
    keep_end(cluster, scratch.start, scratch.end)
    # the free grains' kinetic energy follows the stepped grains' (step_energy) into
    # the period's integral, as it always has: the same sum in the same order
    ke_int = fly(chain, state.x, state.v, stages.acc, cluster.role, h)
    if flags.energy:
        recordings.per_period[p, PA_KINETIC_INT] += ke_int
    pr.toc(pr.P_ADVANCE, t_part)
    return True


@njit(cache=True, inline="always")
def _chain_energy(chain, x, v, contacts):
    """Kinetic plus stored elastic energy [J] of the chain, from an evaluation of
    every contact (cluster.evaluate_all)."""
    kinetic = 0.0
    for i in range(x.shape[0]):
        kinetic += v[i] * v[i]
    elastic = 0.0
    for c in range(x.shape[0] + 1):
        if contacts.elastic[c] > 0.0:
            elastic += law.stored_energy_at(contacts.elastic[c], contacts.overlap[c])
    return 0.5 * chain.mass * kinetic + elastic


@njit(cache=True, inline="always")
def _within_overlap_limit(chain, cs, cluster, end, t, recordings):
    """False (and the run failed) if a closed contact's overlap passed
    integration.max_overlap_fraction."""
    n = cs.shape[0] - 1
    for j in range(cluster.sizes[SZ_CLOSED]):
        c = cluster.closed[j]
        if end.overlap[c] > chain.overlap_limit:
            rec.overlap_fault(recordings, c, n, end.overlap[c], chain.diameter, t)
            return False
    return True


@njit(cache=True, inline="always")
def _follow_step(flags, chain, state, recordings, scratch, t, recording):
    """Feed the step's end (time t, forces scratch.end.force) to the episode and impact recorders."""
    cs = state.contacts
    n = cs.shape[0] - 1
    cluster = scratch.cluster
    if flags.episodes:
        for j in range(cluster.sizes[SZ_CLOSED]):
            c = cluster.closed[j]
            rec.follow_episode(cs, c, t, scratch.end.force[c], scratch.end.overlap[c])
    if flags.impacts:
        rec.follow_walls(state.detectors, t, scratch.end.force[0], scratch.end.force[n], chain.drop_ratio,
                         recording, recordings)


@njit(cache=True, inline="always")
def _apply_event(flags, chain, stepping, state, recordings, scratch, pairs, c, kind, target, t, recording,
                 cf_horizon, off, vw):
    """Contact c's event at t [s]: a start (integrated, or a closed-form pair if it
    qualifies and ends by cf_horizon [s]), a switch or reload to phase ``target``, or an
    end; the walls displaced by off [m] moving at vw [m/s]."""
    x, v, cs = state.x, state.v, state.contacts
    n = x.shape[0]
    dl, rt = law.overlap(c, n, x, v, chain.radius, chain.diameter, chain.x_left0 + off, chain.x_right0 + off, vw)
    if kind == EV_START:
        tau = -1.0
        # under the ramp, only pairs fast enough for the leading-order corrections
        if chain.closed_form and 0 < c < n and rt > 0.0 and chain.switch_width * chain.contact_steps <= rt:
            t_part = pr.tic()
            tau = pair_window(c, t, rt, cf_horizon, state, pairs, chain, stepping, flags.wall_motion)
            pr.toc(pr.P_PAIR_WINDOW, t_part)
        if pr.PROFILE:
            pr.count(pr.C_EV_START, 1)
            pr.count(_start_reason(chain, c, n, rt, tau), 1)
        if tau > 0.0:
            open_pair(c, t, tau, rt, state, pairs, chain, stepping)
        else:
            # a slow start (grazing, touching) begins inside the ramp's band
            cs[c, CS_PHASE] = PHASE_BAND if stepping.band and rt <= chain.half_width else PHASE_COMPRESSION
            scratch.entry_duration_s[c] = -1.0
            if flags.episodes:
                rec.open_episode(cs, c, t, rt)
            else:
                cs[c, CS_ENTRY_SPEED] = rt
    elif kind == EV_SWITCH or kind == EV_RELOAD:
        cs[c, CS_PHASE] = target
        pr.count(pr.C_EV_SWITCH if kind == EV_SWITCH else pr.C_EV_RELOAD, 1)
    elif kind == EV_END:
        pr.count(pr.C_EV_END, 1)
        if flags.episodes:
            # a contact that only touched (no overlap) is no episode, as in the reference
            rec.close_episode(cs, c, t, -rt, recording and cs[c, CS_START] >= chain.record_from
                              and cs[c, CS_MAX_OVERLAP] > 0.0, recordings)
        else:
            cs[c, CS_PHASE] = PHASE_OPEN


@njit(cache=True, inline="always")
def _start_reason(chain, c, n, rt, tau):
    """The probes' count slot of a contact start: closed form, or why it is integrated."""
    if tau > 0.0:
        return pr.C_CLOSED_FORM
    if c == 0 or c == n:
        return pr.C_WALL
    if not chain.closed_form:
        return pr.C_NO_CLOSED_FORM
    if tau == NO_PAIR_OVERLAP and rt > 0.0 and chain.switch_width * chain.contact_steps <= rt:
        return pr.C_OVERLAP_LIMIT
    if tau == NO_PAIR_HORIZON:
        return pr.C_HORIZON
    if tau == NO_PAIR_NEIGHBOUR_CLOSED:
        return pr.C_NEIGHBOUR_CLOSED
    if tau == NO_PAIR_NEIGHBOUR_PAIR:
        return pr.C_NEIGHBOUR_PAIR
    if tau == NO_PAIR_GAP:
        return pr.C_GAP
    return pr.C_SLOW
