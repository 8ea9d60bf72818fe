"""Coexistence where it is known (issue 11's acceptance test), as a slow validation run.

At N = 5, phi = 0.5, f = 50 Hz, 16 starts (replica 0 the paper's, 1-15 random:
granpipe.starts) must find at least two distinct locked states at Gamma = 19 and
at Gamma = 25, each on the master equation: E_t / (n E_1) within 3 % of 1.
Measured before (16 random starts, 1000 periods, contact_steps 32): n = 3 / 2 /
disordered in 9 / 5 / 2 runs at Gamma = 19, n = 4 / 5 in 12 / 4 at Gamma = 25.
"""

import pytest

from granpipe.analysis import summarize_run
from granpipe.analysis.answer import MASTER_TOLERANCE
from granpipe.analysis.states import run_outcome
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.starts import replica_scene

SEED = 20261216     # the default config's replicas.seed
REPLICAS = 16


def outcomes(gamma: float) -> list:
    base = Scene.from_dict({"drive": {"Gamma": gamma}, "observables": {"episodes": False},
                            "integration": {"periods": 1000, "transient_periods": 500, "contact_steps": 32}})
    return [run_outcome(summarize_run(simulate(replica_scene(base, SEED, r), progress=False)))
            for r in range(REPLICAS)]


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [19.0, 25.0])
def test_sixteen_starts_find_two_locked_states_on_the_master_equation(gamma):
    found = outcomes(gamma)
    locked = {o.label: o for o in found if o.resolved and o.n_resonant > 0}
    assert len(locked) >= 2, f"Gamma = {gamma}: states {[o.label for o in found]}"
    distinct_n = {o.n_resonant for o in locked.values()}
    assert len(distinct_n) >= 2, f"Gamma = {gamma}: locked states {sorted(locked)} share one n"
    for o in found:
        if o.resolved and o.n_resonant > 0:
            assert abs(o.E_t_over_nE1 - 1.0) <= MASTER_TOLERANCE, (gamma, o.label, o.E_t_over_nE1)
