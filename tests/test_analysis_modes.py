"""The mode rule on hand-made impact series (granpipe.analysis.modes)."""

import numpy as np
import pytest

from granpipe.analysis import classify
from granpipe.analysis.modes import LOCK_MIN_RESULTANT, energy_n

RNG = np.random.default_rng(11)


def locked(periods, counts, jitter=0.01, level=None):
    """Counts per wall at fixed phases, and an energy level of min(counts) resonant grains."""
    phases = np.column_stack([0.77 + jitter * RNG.standard_normal(periods),
                              0.27 + jitter * RNG.standard_normal(periods)]) % 1.0
    level = min(counts) if level is None else level
    return np.tile(counts, (periods, 1)), phases, np.full(periods, float(level))


@pytest.mark.parametrize("n, mode", [(1, "PRM"), (4, "PRM"), (5, "CRM")])
def test_locked_walls_give_their_count(n, mode):
    c = classify(*locked(200, [n, n]), n_grains=5)
    assert (c.n_resonant, c.n_count, c.mode) == (n, n, mode)
    assert c.locked.all() and (c.resultant > 0.99).all() and c.rules_agree


def test_uniform_phases_are_not_locked_even_with_regular_counts():
    counts = np.full((200, 2), 2)
    phases = RNG.uniform(size=(200, 2))
    c = classify(counts, phases, np.full(200, 0.4), n_grains=3)
    assert c.mode == "NRM" and c.n_resonant == 0 and c.n_count == 0
    assert (c.resultant < LOCK_MIN_RESULTANT / 3).all() and not c.locked.any()
    np.testing.assert_array_equal(c.count_mode, [2, 2])


def test_irregular_counts_at_a_locked_phase_resonate_by_their_energy():
    """The issue's Gamma = 16 case: one locked impact a period plus a weak extra one in
    40 % of the periods, energy 1.15 E_1: the count rule says NRM, the energy rule n = 1."""
    counts, phases, _ = locked(500, [1, 1])
    counts[RNG.uniform(size=500) < 0.4] = 2
    level = 1.15 + 0.05 * RNG.standard_normal(500)
    c = classify(counts, phases, level, n_grains=5)
    assert (c.count_regularity < 0.8).all() and c.locked.all()
    assert (c.n_resonant, c.mode, c.n_count) == (1, "PRM", 0)
    assert not c.rules_agree and c.energy_level == pytest.approx(1.15, abs=0.01)


def test_the_energy_level_rounds_to_the_nearest_count_of_resonant_grains():
    assert [energy_n(x, 5) for x in (0.2, 1.4, 1.6, 3.02, 4.97, 7.0, np.nan)] == [1, 1, 2, 3, 5, 5, 0]


def test_a_wall_hit_in_few_periods_is_not_locked():
    counts, phases, level = locked(200, [1, 1])
    counts[:, 1] = 0
    counts[::10, 1] = 1         # the right wall hit in a tenth of the periods, always at one phase
    phases[counts[:, 1] == 0, 1] = np.nan
    c = classify(counts, phases, level, n_grains=3)
    assert c.resultant[1] > 0.99 and c.impact_presence[1] == pytest.approx(0.1)
    assert c.locked.tolist() == [True, False] and c.n_resonant == 0


def test_a_chain_resting_on_one_wall_is_not_resonant():
    counts, phases, level = locked(200, [1, 0])
    phases[:, 1] = np.nan
    c = classify(counts, phases, level, n_grains=3)
    assert c.locked.tolist() == [True, False] and c.mode == "NRM"


def test_the_count_rule_takes_the_smaller_locked_count_and_at_most_N():
    assert classify(*locked(100, [3, 2]), n_grains=5).n_count == 2
    c = classify(*locked(100, [4, 4]), n_grains=3)
    assert c.mode == "CRM" and c.n_count == 3 and c.n_resonant == 3


def test_occasional_missed_peak_stays_locked():
    counts, phases, level = locked(100, [2, 2])
    counts[::10, 0] = 3  # a split peak every tenth period
    c = classify(counts, phases, level, n_grains=3)
    assert c.n_resonant == 2 and c.n_count == 2


def test_unrecorded_periods_are_refused():
    counts, phases, level = locked(10, [1, 1])
    counts[0] = -1
    with pytest.raises(ValueError, match="recorded"):
        classify(counts, phases, level, n_grains=3)
