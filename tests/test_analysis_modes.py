"""The mode rule on hand-made impact series (granpipe.analysis.modes)."""

import numpy as np
import pytest

from granpipe.analysis import classify
from granpipe.analysis.modes import LOCK_MIN_RESULTANT

RNG = np.random.default_rng(11)


def locked(periods, counts, jitter=0.01):
    phases = np.column_stack([0.77 + jitter * RNG.standard_normal(periods),
                              0.27 + jitter * RNG.standard_normal(periods)]) % 1.0
    return np.tile(counts, (periods, 1)), phases


@pytest.mark.parametrize("n, mode", [(1, "PRM"), (4, "PRM"), (5, "CRM")])
def test_locked_walls_give_their_count(n, mode):
    c = classify(*locked(200, [n, n]), n_grains=5)
    assert (c.n_resonant, c.mode) == (n, mode)
    assert c.locked.all() and (c.resultant > 0.99).all()


def test_uniform_phases_are_not_locked_even_with_regular_counts():
    counts = np.full((200, 2), 2)
    phases = RNG.uniform(size=(200, 2))
    c = classify(counts, phases, n_grains=3)
    assert c.mode == "NRM" and c.n_resonant == 0
    assert (c.resultant < LOCK_MIN_RESULTANT / 3).all() and not c.locked.any()
    np.testing.assert_array_equal(c.count_mode, [2, 2])


def test_irregular_counts_are_not_locked_even_at_fixed_phase():
    counts, phases = locked(200, [2, 2])
    counts[::2] = 1  # half the periods miss an impact
    c = classify(counts, phases, n_grains=3)
    assert c.n_resonant == 0 and (c.count_regularity < 0.8).all()


def test_a_chain_resting_on_one_wall_is_not_resonant():
    counts, phases = locked(200, [1, 0])
    phases[:, 1] = np.nan
    c = classify(counts, phases, n_grains=3)
    assert c.locked.tolist() == [True, False] and c.mode == "NRM"


def test_n_is_the_smaller_locked_count_and_at_most_N():
    assert classify(*locked(100, [3, 2]), n_grains=5).n_resonant == 2
    assert classify(*locked(100, [4, 4]), n_grains=3).mode == "CRM"


def test_occasional_missed_peak_stays_locked():
    counts, phases = locked(100, [2, 2])
    counts[::10, 0] = 3  # a split peak every tenth period
    assert classify(counts, phases, n_grains=3).n_resonant == 2


def test_unrecorded_periods_are_refused():
    counts, phases = locked(10, [1, 1])
    counts[0] = -1
    with pytest.raises(ValueError, match="recorded"):
        classify(counts, phases, n_grains=3)
