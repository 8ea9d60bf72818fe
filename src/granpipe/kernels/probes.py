"""Cycle-counter probes for profiling the event kernel by part, compiled out by default.

With GRANPIPE_KERNEL_PROFILE=1 in the environment at import, the kernels
are compiled (into a cache folder of their own, see :mod:`granpipe.kernels.compiled`)
with probes that read the CPU's cycle counter (LLVM's ``readcyclecounter``,
rdtsc on x86) around each part of the event driver and count what the
driver decides (integrated contacts and why, steps by cluster size); the
totals accumulate in :data:`TOTALS`, indexed by the slots below. Without it
every probe is an empty inline function: the default build is the same code
(benchmarks/profile_kernel.py reads the totals).

A probe costs about 20-40 cycles (two counter reads and two adds), so the
profiled kernel is slower than the default one; the parts' shares are what
counts.
"""

import os

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from granpipe.kernels.compiled import njit

PROFILE = os.environ.get("GRANPIPE_KERNEL_PROFILE", "") == "1"
"""Whether this process compiles the probes in (read once, at import)."""

# parts (cycles in slot p, calls in slot p + N_PARTS)
PART_NAMES = (
    "flight",            # free flights: kinetic integral, exact move, anchor of the walls
    "step_size",         # a step's length from the closed contacts
    "stepping",          # the RKN4 / RK4 stages (and the retaken step)
    "locate",            # watched contacts' geometry at the step's end and the event search
    "step_end",          # forces and accelerations at the step's end, overlap guard
    "energy",            # the step's energy integrals (recorder of per-period energies)
    "recorders",         # episode and wall-force peak recorders
    "advance",           # the step's end becomes the state, the rest of the chain flies
    "events",            # applying an event (pair_window included)
    "pair_window",       # the proof that a pair may be taken in closed form
    "pairs_release",     # releasing the closed-form pairs that have ended
    "restart",           # roles and every contact's force after an event (gather, evaluate_all), or
                         # after a phase change only what it changed (evaluate_phase_change)
    "next_contact",      # next contact among flying grains and walls (wall roots)
    "loop",              # one pass of the driver's loop, everything included (the rest: the
                         # move's horizon, the loop's own tests, the probes themselves)
)
N_PARTS = len(PART_NAMES)
(P_FLIGHT, P_STEP_SIZE, P_STEPPING, P_LOCATE, P_STEP_END, P_ENERGY, P_RECORDERS, P_ADVANCE, P_EVENTS,
 P_PAIR_WINDOW, P_PAIRS_RELEASE, P_RESTART, P_NEXT_CONTACT, P_LOOP) = range(N_PARTS)

# counts (one slot each, after the parts' cycles and calls)
COUNT_NAMES = (
    "start_integrated_wall",          # a wall contact starts (always integrated)
    "start_integrated_no_closed_form",  # integration.closed_form off
    "start_integrated_slow",          # approach rate <= 0 or within the ramp's band criterion
    "start_integrated_overlap_limit",  # pair_window: peak overlap beyond the limit
    "start_integrated_horizon",       # pair_window: would end after the horizon (period end, sample)
    "start_integrated_neighbour_closed",  # pair_window: a neighbouring contact is closed
    "start_integrated_neighbour_pair",  # pair_window: a neighbour is in a closed-form pair
    "start_integrated_gap",           # pair_window: a neighbour or wall may touch within the window
    "start_closed_form",              # taken as a closed-form pair
    "steps_1_closed",                 # steps with one closed contact
    "steps_2_closed",
    "steps_3plus_closed",
    "steps_retaken",                  # steps retaken to an event inside them
    "steps_band",                     # RK4 steps (a contact in the ramp's band)
    "stepped_grains",                 # sum over steps of the stepped grains
    "flights",                        # free-flight moves
    "events_start", "events_switch", "events_end", "events_reload",
    "crossing_searches",              # root searches on a step's cubic or its rate (locate.first_crossing)
    "crossing_searches_skipped",      # rate searches that locate._stays_below proved needless
)
N_COUNTS = len(COUNT_NAMES)
C_FIRST = 2 * N_PARTS
(C_WALL, C_NO_CLOSED_FORM, C_SLOW, C_OVERLAP_LIMIT, C_HORIZON, C_NEIGHBOUR_CLOSED, C_NEIGHBOUR_PAIR, C_GAP,
 C_CLOSED_FORM, C_STEPS_1, C_STEPS_2, C_STEPS_3, C_RETAKEN, C_BAND, C_STEPPED_GRAINS, C_FLIGHTS,
 C_EV_START, C_EV_SWITCH, C_EV_END, C_EV_RELOAD, C_CROSSINGS, C_CROSSINGS_SKIPPED,
 ) = range(C_FIRST, C_FIRST + N_COUNTS)

TOTALS = np.zeros(C_FIRST + N_COUNTS, np.int64)
"""The probes' running totals (cycles and calls per part, then the counts); zero it to restart."""

_TOTALS_ADDRESS = TOTALS.ctypes.data


@intrinsic
def _read_cycles(typingctx):
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=fnty)
        return builder.call(fn, [])
    return types.int64(), codegen


@intrinsic
def _add_to_total(typingctx, slot, amount):
    """TOTALS[slot] += amount, at the array's address (compiled in: the profiled build's
    cache is per process)."""
    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        base = builder.inttoptr(ir.Constant(i64, _TOTALS_ADDRESS), i64.as_pointer())
        ptr = builder.gep(base, [args[0]])
        builder.store(builder.add(builder.load(ptr), args[1]), ptr)
        return context.get_dummy_value()
    return types.void(types.int64, types.int64), codegen


@njit(inline="always")
def tic():
    """The cycle counter now (0 without profiling)."""
    if PROFILE:
        return _read_cycles()
    return 0


@njit(inline="always")
def toc(part, since):
    """Add the cycles from ``since`` to part's total and count a call; returns the
    counter now, so that consecutive parts chain."""
    if PROFILE:
        now = _read_cycles()
        _add_to_total(part, now - since)
        _add_to_total(part + N_PARTS, 1)
        return now
    return 0


@njit(inline="always")
def count(slot, amount):
    """Add amount to a count (nothing without profiling)."""
    if PROFILE:
        _add_to_total(slot, amount)
