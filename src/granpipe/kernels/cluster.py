"""Clusters: which grains a numerical step moves, which contacts it watches, and their forces.

A grain is *active* while one of its contacts is closed (not open: in
compression, separation or the ramp's band). Only the active grains feel a
force, so only they need the numerical step; every other grain flies
exactly. Stepping the whole chain whenever any contact was closed made a
step's cost grow with N (538 ns a step at N = 10 against 356 at N = 5),
while one or two contacts are closed in most steps (N = 10, f = 25 Hz,
Gamma = 25: one in 67 % of the steps, two in 24 %, more in 9 %).

Each grain has a role (``Cluster.role``), set by :func:`gather` after every
event:

======  ===================================================================
ACTIVE  in a closed contact: stepped by the integrator
HALO    free, next to an active grain: stepped with it (no force acts on it,
        so the step moves it as exactly as a flight would), so that its
        contact with the cluster is found on the step's cubic
FREE    flies exactly (:func:`granpipe.kernels.flight.fly`); its contacts
        with other free or halo grains and with the walls are found in
        closed form (:func:`granpipe.kernels.flight.next_contact`)
PAIR    in a closed-form pair (:mod:`granpipe.kernels.pairs`): neither stepped
        nor watched, its window is proven free of other contacts
======  ===================================================================

A step watches the contacts with an active side (the closed ones and the
open ones at a cluster's edge) for events; the other open contacts start at
times known in closed form, which bound the step.

Per-contact arrays (float64[C]) hold, for the watched contacts, the overlap
[m] and its rate [m/s], and for the closed ones the square root of the
overlap, the elastic force F_el [N] and the force F = eta F_el [N]; the force
of an open contact is kept at 0, so a grain's acceleration is
(F_left - F_right) / m + g.
"""

from collections import namedtuple

import math

import numpy as np

from granpipe.kernels.compiled import NO_REFCOUNT, njit
from granpipe.kernels import contact as law
from granpipe.kernels.layout import CS_PHASE, PHASE_OPEN

FREE = 0
HALO = 1
ACTIVE = 2
PAIR = 3

Cluster = namedtuple("Cluster", ["role", "stepped", "closed", "watched", "sizes"])
"""role: int64[N] (FREE, HALO, ACTIVE, PAIR); stepped: uint32[N], the stepped
grains (active and halo) in order; closed, watched: uint32[C], the closed and
the watched contacts in order; sizes: int64[3], how many of each (SZ_*).

The index lists are unsigned because numba wraps a negative index around on
every access through a signed one that it cannot prove non-negative (a load
of the array's length, a compare and a select per array touched, and a
register for each length): with int64 lists that was a quarter of a step at
N = 5 and a third at N = 10 (docs/performance.md)."""

INDEX = np.uint32
"""The index lists' type (see Cluster)."""

SZ_STEPPED = 0
SZ_CLOSED = 1
SZ_WATCHED = 2

Contacts = namedtuple("Contacts", ["overlap", "rate", "root", "elastic", "force"])
"""One evaluation of the contacts (float64[C] each): overlap [m] and rate [m/s] of
the watched contacts, sqrt(max(overlap, 0)) [m^0.5], F_el [N] and F [N] of the
closed ones (F = 0 for every open contact)."""


@njit(cache=True)
def new_cluster(n):
    return Cluster(role=np.zeros(n, np.int64), stepped=np.zeros(n, INDEX),
                   closed=np.zeros(n + 1, INDEX), watched=np.zeros(n + 1, INDEX),
                   sizes=np.zeros(3, np.int64))


@njit(cache=True)
def new_contacts(n):
    zeros = np.zeros(n + 1)
    return Contacts(overlap=zeros.copy(), rate=zeros.copy(), root=zeros.copy(), elastic=zeros.copy(),
                    force=zeros.copy())


@njit(cache=True, inline="always")
def gather(cs, pair_grain, cluster):
    """Roles, stepped grains, closed and watched contacts from the contacts' phases and
    the closed-form pairs (pair_grain[i] >= 0: grain i is in one)."""
    n = cluster.role.shape[0]
    role = cluster.role
    for i in range(n):
        role[i] = PAIR if pair_grain[i] >= 0 else FREE
    n_closed = 0
    for c in range(n + 1):
        if cs[c, CS_PHASE] != PHASE_OPEN:
            cluster.closed[n_closed] = c
            n_closed += 1
            if c > 0:
                role[c - 1] = ACTIVE
            if c < n:
                role[c] = ACTIVE
    for i in range(n):
        if role[i] == FREE and ((i > 0 and role[i - 1] == ACTIVE) or (i < n - 1 and role[i + 1] == ACTIVE)):
            role[i] = HALO
    n_stepped = 0
    for i in range(n):
        if role[i] == ACTIVE or role[i] == HALO:
            cluster.stepped[n_stepped] = i
            n_stepped += 1
    n_watched = 0
    for c in range(n + 1):
        left = role[c - 1] if c > 0 else FREE
        right = role[c] if c < n else FREE
        if (left == ACTIVE or right == ACTIVE) and left != PAIR and right != PAIR:
            cluster.watched[n_watched] = c
            n_watched += 1
    cluster.sizes[SZ_STEPPED] = n_stepped
    cluster.sizes[SZ_CLOSED] = n_closed
    cluster.sizes[SZ_WATCHED] = n_watched


@njit(cache=True, inline="always")
def is_watched_by_flight(role, c, n):
    """Whether contact c's start is found in closed form: no side active or in a pair."""
    if c > 0 and (role[c - 1] == ACTIVE or role[c - 1] == PAIR):
        return False
    if c < n and (role[c] == ACTIVE or role[c] == PAIR):
        return False
    return True


@njit(cache=True, inline="always")
def grain_acceleration(force, i, inv_mass, gravity):
    """Grain i's acceleration [m/s^2] from the contact forces [N] on its two sides."""
    return (force[i] - force[i + 1]) * inv_mass + gravity


@njit(cache=True, inline="always")
def accelerations(cluster, force, acc, inv_mass, gravity):
    """acc [m/s^2] of the stepped grains from the contact forces [N]."""
    for j in range(cluster.sizes[SZ_STEPPED]):
        i = cluster.stepped[j]
        acc[i] = grain_acceleration(force, i, inv_mass, gravity)


@njit(cache=True, inline="always")
def stage_forces(chain, cs, cluster, x, v, off, vw, force):
    """Forces [N] of the closed contacts at positions x [m] (velocities v [m/s], used
    only inside the ramp's band), walls displaced by off [m] moving at vw [m/s]."""
    n = x.shape[0]
    for j in range(cluster.sizes[SZ_CLOSED]):
        c = cluster.closed[j]
        d, rate = law.overlap(c, n, x, v, chain.radius, chain.diameter, chain.x_left0 + off, chain.x_right0 + off,
                              vw)
        f = 0.0
        if d > 0.0:
            f = law.eta(cs[c, CS_PHASE], rate, chain.eta_sep, chain.half_width) * law.elastic_force(
                law.stiffness_of(c, n, chain.k_grain, chain.k_wall), d)
        force[c] = f


@njit(cache=True, inline="always")
def watched_geometry(chain, cluster, x, v, off, vw, evaluation):
    """Overlaps [m] and rates [m/s] of the watched contacts into evaluation."""
    n = x.shape[0]
    for j in range(cluster.sizes[SZ_WATCHED]):
        c = cluster.watched[j]
        d, rate = law.overlap(c, n, x, v, chain.radius, chain.diameter, chain.x_left0 + off, chain.x_right0 + off,
                              vw)
        evaluation.overlap[c] = d
        evaluation.rate[c] = rate


@njit(cache=True, inline="always")
def closed_forces(chain, cs, cluster, evaluation):
    """sqrt of the overlap, F_el and F [N] of the closed contacts from the evaluation's overlaps and rates."""
    n = cs.shape[0] - 1
    for j in range(cluster.sizes[SZ_CLOSED]):
        c = cluster.closed[j]
        d = evaluation.overlap[c]
        root = 0.0
        elastic = 0.0
        if d > 0.0:
            root = math.sqrt(d)
            elastic = law.stiffness_of(c, n, chain.k_grain, chain.k_wall) * d * root
        evaluation.root[c] = root
        evaluation.elastic[c] = elastic
        eta = law.eta(cs[c, CS_PHASE], evaluation.rate[c], chain.eta_sep, chain.half_width)
        evaluation.force[c] = eta * elastic


@njit(cache=True, inline="always")
def evaluate_all(chain, state, off, vw, start, end, acc, inv_mass):
    """Every contact's overlap, rate and force into start (and end, whose forces the
    stages overwrite: an open contact's stay 0) and every grain's acceleration [m/s^2]
    into acc, from the state (x, v, contacts' phases) with the walls displaced by off
    [m] moving at vw [m/s]: after an event, and at a period's start, where the step
    sequence restarts from the state alone. Inlined, like gather: a call passed the
    bundles' hundreds of words on the stack (docs/performance.md)."""
    n = state.x.shape[0]
    for c in range(n + 1):
        _evaluate_contact(chain, state, off, vw, start, end, c)
    for i in range(n):
        acc[i] = grain_acceleration(start.force, i, inv_mass, chain.gravity)


@njit(cache=True, inline="always")
def evaluate_phase_change(chain, state, off, vw, start, end, acc, inv_mass, c):
    """What :func:`evaluate_all` would change after closed contact c changed phase (a
    switch or a reload: no contact opened or closed, so the roles and lists stand):
    c's force with its new eta, both wall contacts at the walls (off, vw) anchored at
    the event (the step's end had them from the walls' rotation), and the
    accelerations of their grains. The other watched contacts' values at the step's
    end are already those evaluate_all would compute (the same x, v, phases and
    formulas), and the unwatched ones' are not read before the next full restart: the
    run is the same, bit for bit (benchmarks/kernel_digest.py)."""
    n = state.x.shape[0]
    _evaluate_contact(chain, state, off, vw, start, end, 0)
    _evaluate_contact(chain, state, off, vw, start, end, n)
    _evaluate_contact(chain, state, off, vw, start, end, c)
    acc[0] = grain_acceleration(start.force, 0, inv_mass, chain.gravity)
    acc[n - 1] = grain_acceleration(start.force, n - 1, inv_mass, chain.gravity)
    if c > 0:
        acc[c - 1] = grain_acceleration(start.force, c - 1, inv_mass, chain.gravity)
    if c < n:
        acc[c] = grain_acceleration(start.force, c, inv_mass, chain.gravity)


@njit(cache=True, inline="always")
def _evaluate_contact(chain, state, off, vw, start, end, c):
    """Contact c's overlap, rate, root, F_el and F from the state into start and end (see evaluate_all)."""
    x, v, cs = state.x, state.v, state.contacts
    n = x.shape[0]
    d, rate = law.overlap(c, n, x, v, chain.radius, chain.diameter, chain.x_left0 + off, chain.x_right0 + off, vw)
    root = 0.0
    elastic = 0.0
    force = 0.0
    if cs[c, CS_PHASE] != PHASE_OPEN and d > 0.0:
        root = math.sqrt(d)
        elastic = law.stiffness_of(c, n, chain.k_grain, chain.k_wall) * d * root
        force = law.eta(cs[c, CS_PHASE], rate, chain.eta_sep, chain.half_width) * elastic
    for evaluation in (start, end):
        evaluation.overlap[c] = d
        evaluation.rate[c] = rate
        evaluation.root[c] = root
        evaluation.elastic[c] = elastic
        evaluation.force[c] = force


@njit(cache=True, inline="always")
def keep_end(cluster, start, end):
    """The step's end becomes the next step's start: overlaps and rates of the watched
    contacts, roots and forces of the closed ones."""
    for j in range(cluster.sizes[SZ_WATCHED]):
        c = cluster.watched[j]
        start.overlap[c] = end.overlap[c]
        start.rate[c] = end.rate[c]
    for j in range(cluster.sizes[SZ_CLOSED]):
        c = cluster.closed[j]
        start.root[c] = end.root[c]
        start.elastic[c] = end.elastic[c]
        start.force[c] = end.force[c]
