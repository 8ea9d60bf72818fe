"""The study's answer (granpipe.analysis.answer) on a synthetic state table with known states."""

import numpy as np
import pytest

from granpipe.analysis import answer as A
from granpipe.analysis.states import aggregate_states
from test_analysis_states import LOCKED2, LOCKED3, summary_of
from test_analysis_synthetic import synthetic_scene

LOCKED1 = [("locked", 1, 600)]
# N = 3: Gamma -> replica plans; replica 0 (the paper's start) is the first of each list
REPLICAS = {16.0: [LOCKED2] * 8, 18.0: [LOCKED3] * 2 + [LOCKED2] * 6, 20.0: [LOCKED2] * 4 + [LOCKED3] * 4,
            22.0: [LOCKED3] * 8}
UP = {16.0: LOCKED2, 18.0: LOCKED2, 20.0: LOCKED2, 22.0: LOCKED3}
DOWN = {16.0: LOCKED2, 18.0: LOCKED3, 20.0: LOCKED3, 22.0: LOCKED3}


@pytest.fixture(scope="module")
def states():
    summaries = []
    for gamma, plan in REPLICAS.items():
        scene = synthetic_scene(N=3, Gamma=gamma)
        summaries += [summary_of(scene, b, seed=r + int(gamma), replica=r) for r, b in enumerate(plan)]
        for direction, branch in (("up", UP), ("down", DOWN)):
            summaries.append(summary_of(scene, branch[gamma], seed=3, start_origin="continuation",
                                        direction=direction))
    summaries.append(summary_of(synthetic_scene(N=3, Gamma=16.0), LOCKED1, seed=4, start_origin="seed"))
    return aggregate_states(summaries)


def test_the_sweeps_as_runs_of_equal_n(states):
    assert A.up_sweep_modes(states, 3) == [{"n": 2, "Gamma_from": 16.0, "Gamma_to": 20.0},
                                          {"n": 3, "Gamma_from": 22.0, "Gamma_to": 22.0}]
    assert A.up_sweep_modes(states, 3, "down") == [{"n": 3, "Gamma_from": 22.0, "Gamma_to": 18.0},
                                                  {"n": 2, "Gamma_from": 16.0, "Gamma_to": 16.0}]


def test_coexistence_ranges_with_their_fractions(states):
    (first,) = A.coexistence_ranges(states, 3)
    assert (first["Gamma_from"], first["Gamma_to"]) == (16.0, 20.0)   # 16: a seed found n = 1 beside n = 2
    assert first["states"]["n3 3|3"] == pytest.approx((0 + 2 / 8 + 4 / 8) / 3, abs=1e-3)
    assert first["states"]["n1 1|1"] == 0.0


def test_a_state_found_by_a_seed_only(states):
    one = A.states_with_n(states, 3, 1)
    assert one["found_at_Gamma"] == [16.0] and one["by_replicas_at_Gamma"] == []
    two = A.states_with_n(states, 3, 2)
    assert two["largest_fraction"] == 1.0 and two["largest_fraction_at_Gamma"] == 16.0


def test_where_the_paper_s_start_lands_in_a_minority_state(states):
    assert A.paper_minority(states, 3) == [{"Gamma": 18.0, "n": 3, "state": "n3 3|3", "fraction": 0.25}]


def test_master_equation_and_phase_per_state(states):
    m = A.master_equation_per_state(states)
    assert m["within_tolerance"] == 1.0 and abs(m["mean"] - 1.0) < 0.01
    fits = {(f["n"], f["wall"]): f for f in A.phase_fit_per_state(states, 3)}
    assert set(fits) == {(2, "left"), (2, "right"), (3, "left"), (3, "right")}
    assert fits[(2, "left")]["intercept"] == pytest.approx(0.77, abs=0.01)   # the synthetic locked phase
    assert abs(fits[(2, "left")]["slope"]) < 1e-3


def test_the_whole_answer_is_plain_data(states):
    import json

    out = A.answer(states)
    assert json.loads(json.dumps(out))["per_N"]["3"]["paper_minority"][0]["Gamma"] == 18.0
    assert out["replicas"] == 8
