"""One numerical step of the event integrator's clusters: its size, its stages, its energy.

Only the stepped grains (:mod:`granpipe.kernels.cluster`) move here; the
closed contacts' forces drive them. A step is 4th-order Runge-Kutta-Nystrom
(3 force evaluations), or classic RK4 on (x, v) while a contact is in the
ramp's band, where the force depends on the rate. The walls come from
(sin, cos) of omega t by rotation (:mod:`granpipe.kernels.walls`). The
functions take the kernel state and the event integrator's work arrays
whole (``scratch``, :class:`granpipe.kernels.event.Scratch`: the cluster, the
contacts' evaluations at the step's start and end, the stages).

Step size (:func:`step_size`): each closed contact's closed-form duration at
its entry speed (or its local period, if shorter) over ``contact_steps``;
near the start and end of an overlap, where delta^1.5 is singular, steps are
graded as (time from the end)^(5/8) down to tau contact_steps^-1.6, which
restores 4th order: geometric grading left the errors at O(h^2.5-3)
(tests/test_event.py::test_collisions_match_closed_form,
granpipe.accuracy.collision_ladder).

Energy integrals over a step (:func:`step_energy`) use the trapezoid rule
with the endpoint-derivative correction (O(h^4)); dissipation is exact,
(1 - eta) times the stored energy's drop over a separation step, and the same
quadrature of (F_el - F)(-rate) over a band step (negative while the band
compresses, F < F_el at rate > 0; positive net over a band passage).
"""

import math
from collections import namedtuple

import numpy as np

from granpipe.kernels import contact as law
from granpipe.kernels.cluster import SZ_CLOSED, SZ_STEPPED, accelerations, grain_acceleration, stage_forces
from granpipe.kernels.compiled import njit
from granpipe.kernels.layout import (
    CS_ENTRY_SPEED, CS_PHASE, PA_DISSIPATED, PA_DURATION, PA_ELASTIC_INT, PA_KINETIC_INT, PA_WORK_LEFT,
    PA_WORK_RIGHT, PHASE_BAND, PHASE_SEPARATION,
)
from granpipe.kernels.walls import advance, walls

# Near an end of the overlap (time s from it) the force ~ s^1.5 has a fourth
# derivative ~ s^-2.5, so an RKN4 step h there errs by ~ h^5 s^-2.5. Steps
# h = h_nom (s / s_g)^(5/8) inside the zone s < s_g = GRADE_ZONE tau make that
# error uniform, O(h_nom^4) in all, where geometric grading leaves O(h_nom^2.5).
# The collision errors this grading gives are measured by
# granpipe.accuracy.collision_ladder and held by
# tests/test_event.py::test_collisions_match_closed_form (below 1e-6 at 32
# steps, 1e-8 at 128); 0.1 itself was chosen, not tuned (no test varies it).
GRADE_ZONE = 0.1

# The grading's floor: a graded step is at least h_nom contact_steps^GRADE_FLOOR_POWER
# (tau contact_steps^-1.6), so the first step after a start (s = 0, where the
# grading alone gives 0) has a length. Chosen with the grading, not tuned: no
# test or measurement isolates the exponent; the same collision tests hold the
# errors it is part of.
GRADE_FLOOR_POWER = -0.6

# Ramp switch (contact.switch = "ramp", width w > 0): inside the band
# |rate| <= w/2 the force depends on the rate, so a step there is classic RK4
# on (x, v) instead of RKN4, limited to w / (BAND_STEPS |relative acceleration|)
# (the band passage resolved) and to BAND_STIFF / lambda, lambda = (1 - eta_sep)
# F_el / (mu w) the rate's relaxation constant inside the band (RK4 stays
# accurate where the rate slides inside the band). Both chosen with the ramp,
# not tuned: no test varies them; the ramp's collision test holds the errors
# they are part of (tests/test_hard_cases.py::test_ramp_collision_energy_ratio,
# the event cases within 1e-3 of the predicted correction).
BAND_STEPS = 4.0
BAND_STIFF = 0.5

Stages = namedtuple("Stages", [
    "acc",                      # accelerations at the step's start [m/s^2], float64[N]
    "k2", "k3", "k4", "xs", "vs", "v2", "v3",  # stages
    "x1", "v1", "acc_end",      # the step's end
])
"""A step's work arrays (float64[N]; only the stepped grains' entries are used)."""


@njit(cache=True)
def new_stages(n):
    zeros = np.zeros(n)
    return Stages(acc=zeros.copy(), k2=zeros.copy(), k3=zeros.copy(), k4=zeros.copy(), xs=zeros.copy(),
                  vs=zeros.copy(), v2=zeros.copy(), v3=zeros.copy(), x1=zeros.copy(), v1=zeros.copy(),
                  acc_end=zeros.copy())


@njit(cache=True, inline="always")
def _grade(fraction):
    """fraction^(5/8) (the grading's GRADE_POWER) by square roots, cheaper than a power."""
    root = math.sqrt(fraction)
    return root * math.sqrt(math.sqrt(root))


@njit(cache=True, inline="always")
def step_size(chain, stepping, state, scratch, aw):
    """(h [s], whether a contact is in the ramp's band) for a step from the start
    evaluation scratch.start (overlaps, rates, roots of the closed contacts);
    scratch.stages.acc [m/s^2] are the grains' accelerations there, aw [m/s^2] the
    walls'. scratch.entry_duration_s caches each contact's elastic duration at its entry
    speed (-1: not yet)."""
    cs = state.contacts
    cluster, start, acc = scratch.cluster, scratch.start, scratch.stages.acc
    entry_duration = scratch.entry_duration_s
    n = cs.shape[0] - 1
    any_band = False
    h = stepping.step_max_s
    for j in range(cluster.sizes[SZ_CLOSED]):
        c = cluster.closed[j]
        dl = start.overlap[c]
        rt = start.rate[c]
        kc = law.stiffness_of(c, n, chain.k_grain, chain.k_wall)
        muc = law.reduced_mass_of(c, n, chain.mass, stepping.mu_grain_kg)
        speed = abs(rt)
        if speed <= cs[c, CS_ENTRY_SPEED]:
            # the closed-form duration at the entry speed, computed once per episode
            if entry_duration[c] < 0.0:
                entry_duration[c] = law.elastic_duration(kc, muc, cs[c, CS_ENTRY_SPEED])
            scale = entry_duration[c]
        else:
            scale = law.elastic_duration(kc, muc, speed)
        dpos = max(dl, 0.0)
        if dpos > 0.0:
            # four inverse local angular frequencies: the elastic duration at delta_max
            scale = min(scale, 4.0 / math.sqrt(law.stiffness(kc, start.root[c]) / muc))
        hc = scale * stepping.inv_steps
        if rt != 0.0:
            # graded steps at the singular ends of the overlap (see GRADE_*)
            to_zero = dpos / abs(rt)
            if to_zero < GRADE_ZONE * scale:
                hc *= max(stepping.min_fraction, _grade(to_zero / (GRADE_ZONE * scale)))
        if cs[c, CS_PHASE] == PHASE_BAND:
            # resolve the band passage and the rate's relaxation inside it (BAND_*)
            any_band = True
            racc = abs(law.closing_rate(c, n, acc, aw))
            if racc > 0.0:
                hc = min(hc, chain.switch_width / (BAND_STEPS * racc))
            lam = law.band_relaxation_rate(chain.eta_sep, kc, dpos, chain.switch_width, muc)
            if lam > 0.0:
                hc = min(hc, BAND_STIFF / lam)
        h = min(h, hc)
    return h, any_band


@njit(cache=True, inline="always")
def rkn4_step(chain, stepping, state, scratch, sin0, cos0, h):
    """One RKN4 step of length h [s] of the stepped grains from (state.x, state.v,
    stages.acc) to (stages.x1, stages.v1), walls at (sin0, cos0) of omega t; the
    stages' forces go through scratch.end.force. Returns (sin, cos) of omega (t + h)."""
    x, v, cs = state.x, state.v, state.contacts
    cluster, stages, end = scratch.cluster, scratch.stages, scratch.end
    acc, k2, k3, xs = stages.acc, stages.k2, stages.k3, stages.xs
    m = cluster.sizes[SZ_STEPPED]
    for j in range(m):
        i = cluster.stepped[j]
        xs[i] = x[i] + 0.5 * h * v[i] + 0.125 * h * h * acc[i]
    sin_h, _ = advance(sin0, cos0, chain.omega, 0.5 * h)
    stage_forces(chain, cs, cluster, xs, v, chain.amplitude * sin_h, 0.0, end.force)
    sin1, cos1 = advance(sin0, cos0, chain.omega, h)
    off1, vw1, _ = walls(sin1, cos1, chain.amplitude, chain.omega)
    # each stage's accelerations (cluster.accelerations) in the pass that uses them:
    # a pass over the stepped grains costs more than its arithmetic
    force = end.force
    for j in range(m):
        i = cluster.stepped[j]
        k2[i] = grain_acceleration(force, i, stepping.inv_mass, chain.gravity)
        xs[i] = x[i] + h * v[i] + 0.5 * h * h * k2[i]
    stage_forces(chain, cs, cluster, xs, v, off1, vw1, force)
    for j in range(m):
        i = cluster.stepped[j]
        k3[i] = grain_acceleration(force, i, stepping.inv_mass, chain.gravity)
        stages.x1[i] = x[i] + h * v[i] + h * h / 6.0 * (acc[i] + 2.0 * k2[i])
        stages.v1[i] = v[i] + h / 6.0 * (acc[i] + 4.0 * k2[i] + k3[i])
    return sin1, cos1


@njit(cache=True, inline="always")
def rk4_step(chain, stepping, state, scratch, sin0, cos0, h):
    """One classic RK4 step on (x, v), as :func:`rkn4_step` (a contact in the ramp's
    band: the force depends on the rate)."""
    x, v, cs = state.x, state.v, state.contacts
    cluster, stages, end = scratch.cluster, scratch.stages, scratch.end
    acc, k2, k3, k4 = stages.acc, stages.k2, stages.k3, stages.k4
    xs, vs, v2, v3 = stages.xs, stages.vs, stages.v2, stages.v3
    m = cluster.sizes[SZ_STEPPED]
    sin_h, cos_h = advance(sin0, cos0, chain.omega, 0.5 * h)
    off_h, vw_h, _ = walls(sin_h, cos_h, chain.amplitude, chain.omega)
    for j in range(m):
        i = cluster.stepped[j]
        xs[i] = x[i] + 0.5 * h * v[i]
        vs[i] = v[i] + 0.5 * h * acc[i]
    stage_forces(chain, cs, cluster, xs, vs, off_h, vw_h, end.force)
    accelerations(cluster, end.force, k2, stepping.inv_mass, chain.gravity)
    for j in range(m):
        i = cluster.stepped[j]
        v2[i] = vs[i]
        xs[i] = x[i] + 0.5 * h * v2[i]
        vs[i] = v[i] + 0.5 * h * k2[i]
    stage_forces(chain, cs, cluster, xs, vs, off_h, vw_h, end.force)
    accelerations(cluster, end.force, k3, stepping.inv_mass, chain.gravity)
    sin1, cos1 = advance(sin0, cos0, chain.omega, h)
    off1, vw1, _ = walls(sin1, cos1, chain.amplitude, chain.omega)
    for j in range(m):
        i = cluster.stepped[j]
        v3[i] = vs[i]
        xs[i] = x[i] + h * v3[i]
        vs[i] = v[i] + h * k3[i]
    stage_forces(chain, cs, cluster, xs, vs, off1, vw1, end.force)
    accelerations(cluster, end.force, k4, stepping.inv_mass, chain.gravity)
    for j in range(m):
        i = cluster.stepped[j]
        stages.x1[i] = x[i] + h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + vs[i])
        stages.v1[i] = v[i] + h / 6.0 * (acc[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return sin1, cos1


@njit(cache=True, inline="always")
def take_step(cluster, stages, x, v):
    """The step's end becomes the stepped grains' state: positions, velocities,
    accelerations."""
    for j in range(cluster.sizes[SZ_STEPPED]):
        i = cluster.stepped[j]
        x[i] = stages.x1[i]
        v[i] = stages.v1[i]
        stages.acc[i] = stages.acc_end[i]


@njit(cache=True, inline="always")
def _trapezoid(h, f_a, f_b, df_a, df_b):
    """int f dt over h [s] from f and its time derivative at both ends, O(h^5)."""
    return 0.5 * h * (f_a + f_b) + h * h / 12.0 * (df_a - df_b)


@njit(cache=True, inline="always")
def step_energy(chain, state, scratch, h, vw, aw, vw1, aw1, per_period, p):
    """The step's energy integrals into period p: kinetic energy of the stepped grains
    (state.v at the start, stages.v1 at the end), elastic energy, wall work and
    dissipation of the closed contacts (scratch.start, scratch.end); walls' speed
    [m/s] and acceleration [m/s^2] (vw, aw) at the start, (vw1, aw1) at the end."""
    v, cs = state.v, state.contacts
    cluster, stages, start, end = scratch.cluster, scratch.stages, scratch.start, scratch.end
    n = cs.shape[0] - 1
    ke_0 = 0.0
    ke_1 = 0.0
    dke_0 = 0.0
    dke_1 = 0.0
    for j in range(cluster.sizes[SZ_STEPPED]):
        i = cluster.stepped[j]
        ke_0 += v[i] * v[i]
        ke_1 += stages.v1[i] * stages.v1[i]
        dke_0 += v[i] * stages.acc[i]
        dke_1 += stages.v1[i] * stages.acc_end[i]
    pe_0 = 0.0
    pe_1 = 0.0
    dpe_0 = 0.0
    dpe_1 = 0.0
    diss = 0.0
    work_left = 0.0
    work_right = 0.0
    for j in range(cluster.sizes[SZ_CLOSED]):
        c = cluster.closed[j]
        phase = cs[c, CS_PHASE]
        kc = law.stiffness_of(c, n, chain.k_grain, chain.k_wall)
        da = max(start.overlap[c], 0.0)
        db = max(end.overlap[c], 0.0)
        r0 = start.rate[c]
        r1 = end.rate[c]
        stored_a = law.stored_energy_at(start.elastic[c], da)
        stored_b = law.stored_energy_at(end.elastic[c], db)
        pe_0 += stored_a
        pe_1 += stored_b
        dpe_0 += start.elastic[c] * r0
        dpe_1 += end.elastic[c] * r1
        eta_a, slope_a = law.eta_and_slope(phase, r0, chain.eta_sep, chain.half_width)
        eta_b, slope_b = law.eta_and_slope(phase, r1, chain.eta_sep, chain.half_width)
        # d eta / dt at both ends (nonzero only inside the ramp's band)
        deta_a = 0.0
        deta_b = 0.0
        if phase == PHASE_SEPARATION:
            diss += law.separation_dissipation(chain.eta_sep, stored_a, stored_b)
        elif phase == PHASE_BAND:
            # (F_el - F)(-rate) by the trapezoid with endpoint derivatives, O(h^5);
            # negative where the band compresses (F < F_el at rate > 0)
            racc_a = law.closing_rate(c, n, stages.acc, aw)
            racc_b = law.closing_rate(c, n, stages.acc_end, aw1)
            deta_a = slope_a * racc_a
            deta_b = slope_b * racc_b
            q_a, dq_a = law.band_dissipation_rate(eta_a, deta_a, kc, da, start.root[c], r0, racc_a)
            q_b, dq_b = law.band_dissipation_rate(eta_b, deta_b, kc, db, end.root[c], r1, racc_b)
            diss += _trapezoid(h, q_a, q_b, dq_a, dq_b)
        if c == 0 or c == n:
            # wall power F v_w and its derivative, at both ends
            f_a, df_a = law.force_and_rate(eta_a, deta_a, kc, da, start.root[c], r0)
            f_b, df_b = law.force_and_rate(eta_b, deta_b, kc, db, end.root[c], r1)
            work = _trapezoid(h, f_a * vw, f_b * vw1, df_a * vw + f_a * aw, df_b * vw1 + f_b * aw1)
            if c == 0:
                work_left += work
            else:
                work_right -= work
    per_period[p, PA_KINETIC_INT] += 0.5 * chain.mass * (0.5 * h * (ke_0 + ke_1) + h * h / 6.0 * (dke_0 - dke_1))
    per_period[p, PA_ELASTIC_INT] += _trapezoid(h, pe_0, pe_1, dpe_0, dpe_1)
    per_period[p, PA_WORK_LEFT] += work_left
    per_period[p, PA_WORK_RIGHT] += work_right
    per_period[p, PA_DISSIPATED] += diss
    per_period[p, PA_DURATION] += h
