"""The analysis on short simulated runs at clearly separated Gamma (N = 3).

Gamma = 35 locks into the complete-resonance mode within about 20 periods;
Gamma = 5 stays disordered. 40 periods at dt = 4e-8 s keep both runs cheap.
"""

import numpy as np
import pytest

from granpipe.analysis import aggregate, summarize_run
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.starts import replica_scene

WINDOW = (20, 40)
ENERGY_WINDOW = (30, 40)


def run(Gamma):
    return simulate(Scene.from_dict({"grains": {"N": 3}, "drive": {"Gamma": Gamma},
                                     "integration": {"periods": 40, "dt_s": 4e-8}}), progress=False)


@pytest.fixture(scope="module")
def summaries():
    return {G: summarize_run(run(G), window=WINDOW, energy_window=ENERGY_WINDOW) for G in (5.0, 35.0)}


def test_high_gamma_is_complete_resonance_locked_after_the_walls_extremes(summaries):
    s = summaries[35.0]
    assert s["mode"].item() == "CRM" and s["n_resonant"].item() == 3
    assert s["impact_count_mode"].values.tolist() == [3, 3]
    assert (s["impact_phase_resultant"].values > 0.98).all()
    lag = s["impact_phase_lag"].values
    assert ((lag > 0.0) & (lag < 0.1)).all()   # later than the extreme, by little (SPEC section 3)
    assert s["E_t_over_nE1"].item() == pytest.approx(1.0, abs=0.15)
    assert s["final_state_mode"].item() == "CRM" and not s["window_spans_switch"].item()


def test_low_gamma_is_non_resonant(summaries):
    s = summaries[5.0]
    assert s["mode"].item() == "NRM" and s["n_resonant"].item() == 0
    assert (s["impact_phase_resultant"].values < 0.6).all()
    assert s["E_t"].item() < 0.2 * summaries[35.0]["E_t"].item()


def test_contact_durations_follow_hertz_at_the_measured_speeds(summaries):
    for s in summaries.values():
        assert (s["contact_episodes"].values > 10).all()
        np.testing.assert_allclose(s["contact_duration_ratio"].values, 1.0, atol=0.03)
        assert (s["contact_duration_T"].values < 1e-2).all()   # collisions last ~1e-3 T


def test_simulated_sweep_aggregates(summaries):
    sweep = aggregate(list(summaries.values()))
    assert sweep["n_resonant"].squeeze().values.tolist() == [0.0, 3.0]


def test_outer_grains_locked_amid_disorder_are_mode_one():
    """The issue's Gamma = 16 point: both walls phase-locked (R > 0.99) while a period holds one
    impact in well under 80 % of the periods; E_t / E_1 a little above 1. The energy rule calls
    it n = 1 (PRM, as the paper describes it), the count rule NRM: reported as a disagreement.

    Which state a start lands in is chaotic: the paper's start found this state with one
    kernel and n = 2 after the cluster-stepping kernel's round-off changes, while 6 of 8
    replicas find it. So the test takes the first four starts and requires the state in at
    least one, and the rule's verdict on every run that shows it."""
    base = Scene.from_dict({"drive": {"Gamma": 16.0}, "observables": {"episodes": False},
                            "integration": {"periods": 1000, "transient_periods": 500, "contact_steps": 32}})
    runs = [summarize_run(simulate(replica_scene(base, 20261216, r), progress=False)) for r in range(4)]
    mode_one = [s for s in runs if (s["impact_phase_resultant"].values > 0.99).all()
                and (s["impact_count_regularity"].values < 0.8).all() and 1.0 < s["energy_level"].item() < 1.5]
    assert mode_one
    for s in mode_one:
        assert s["n_resonant"].item() == 1 and s["mode"].item() == "PRM"
        assert s["n_resonant_count"].item() == 0 and not s["rules_agree"].item()
