"""The kernels' bundles: a KernelState holds everything an integrator carries
across a period boundary, and the flags reach the kernels as they were set.

A run stopped at a period boundary and continued from a copy of its state
(what a restart from a file does) must be bit-identical to the run that never
stopped; a value that survived only in a kernel's locals would break that.
"""

from __future__ import annotations

import numpy as np
import pytest

from granpipe import physics
from granpipe.kernels.chain import Flags, read_flags
from granpipe.kernels.layout import RC_SAMPLES, KernelState
from granpipe.scene import Scene
from granpipe.simulate import RUNNERS, allocate, flag_bits

PERIODS = {"event": (12, 5), "verlet": (3, 1)}
"""integrator: (periods, the period boundary to stop at)."""
CHAINS = {
    # in flight at the stop; a trajectory window spans it
    "flying": {"drive": {"Gamma": 25.0}},
    # pressed onto the left wall by a strong gravity: every grain contact is closed at the
    # stop, mid-episode, and the left wall's peak detector is tracking
    "resting": {"drive": {"Gamma": 2.0}, "effects": {"gravity": True, "gravity_m_s2": -200.0}},
}


@pytest.mark.parametrize("integrator", list(PERIODS))
@pytest.mark.parametrize("chain", list(CHAINS))
@pytest.mark.parametrize("switch", ["ramp", "hysteresis"])
def test_run_continues_bit_identically_from_a_copy_of_its_state(integrator, chain, switch):
    periods, stop = PERIODS[integrator]
    scene = Scene.from_dict({
        **CHAINS[chain], "contact": {"switch": switch},
        "integration": {"integrator": integrator, "periods": periods, "transient_periods": 1},
        "observables": {"trajectory_windows": [[stop - 0.5, stop + 1.5]], "trajectory_interval_s": 2e-5}})
    derived = physics.derive(scene)
    whole, split = allocate(scene, derived), allocate(scene, derived)
    kernel, bits = RUNNERS[integrator], flag_bits(whole.flags)
    assert kernel(bits, whole.params, whole.state, whole.recordings, 0, periods) == 0  # in one call
    assert kernel(bits, split.params, split.state, split.recordings, 0, stop) == 0
    if chain == "resting":
        assert (split.state.contacts[:-1, 0] != 0).all()
    restored = KernelState(*(np.array(a, copy=True) for a in split.state))
    assert kernel(bits, split.params, restored, split.recordings, stop, periods) == 0
    for name, a, b in zip(KernelState._fields, whole.state, restored):
        assert a.tobytes() == b.tobytes(), f"state.{name} differs"
    for name, a, b in zip(whole.recordings._fields, whole.recordings, split.recordings):
        assert a.tobytes() == b.tobytes(), f"recordings.{name} differs"
    assert whole.recordings.counts[RC_SAMPLES] > 0


@pytest.mark.parametrize("name", Flags._fields)
def test_each_flag_reaches_the_kernel_alone(name):
    flags = Flags(**{f: f == name for f in Flags._fields})
    assert read_flags(flag_bits(flags)) == flags
    assert read_flags(flag_bits(Flags(*([True] * len(Flags._fields))))) == Flags(*([True] * len(Flags._fields)))
