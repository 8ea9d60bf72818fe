"""The state table (granpipe.analysis.states) on synthetic replicas with known fractions."""

import numpy as np
import pytest

from granpipe.analysis import summarize_run
from granpipe.analysis.states import (DISORDERED, aggregate_states, label_order, run_outcome,
                                      state_label, wilson_interval)
from test_analysis_synthetic import disordered_block, locked_block, synthetic_run, synthetic_scene

WINDOWS = {"window": (100, 600), "energy_window": (500, 600)}


def summary_of(scene, blocks, seed, **attrs):
    """Summarise a run made of consecutive blocks: ("locked", n, periods) or ("disordered", periods)."""
    rng = np.random.default_rng(seed)
    parts = [locked_block(rng, b[2], b[1], scene) if b[0] == "locked" else disordered_block(rng, b[1], scene)
             for b in blocks]
    counts, phases, energy = (np.concatenate(part) for part in zip(*parts))
    s = summarize_run(synthetic_run(scene, counts, phases, energy), **WINDOWS)
    s.attrs.update(attrs)
    return s


LOCKED3 = [("locked", 3, 600)]
LOCKED2 = [("locked", 2, 600)]
DISORDERED_RUN = [("disordered", 600)]
LATE_SWITCH = [("locked", 2, 560), ("locked", 3, 40)]   # ends 40 periods into a new state


@pytest.fixture(scope="module")
def sweep():
    summaries = []
    for gamma, plan in ((20.0, [LOCKED3] * 5 + [LOCKED2] * 2 + [LATE_SWITCH]),
                        (22.0, [LOCKED3] * 7 + [DISORDERED_RUN])):
        scene = synthetic_scene(N=3, Gamma=gamma)
        for r, blocks in enumerate(plan):
            summaries.append(summary_of(scene, blocks, seed=100 * r + int(gamma), replica=r))
        # a seed and a continuation step at Gamma = 22 find n = 2, which no replica did
        if gamma == 22.0:
            summaries.append(summary_of(scene, LOCKED2, seed=7, start_origin="seed"))
            summaries.append(summary_of(scene, LOCKED2, seed=8, start_origin="continuation", direction="up"))
    return aggregate_states(summaries)


def at(sweep, gamma):
    return sweep.sel(Gamma=gamma, phi=0.5, N=3, f=50.0)


def test_labels_are_matched_across_points_in_a_fixed_order(sweep):
    assert list(sweep["attractor"].values) == [DISORDERED, "n2 2|2", "n3 3|3"]
    assert list(sweep["attractor_n_resonant"].values) == [0, 2, 3]


def test_fractions_count_replicas_only(sweep):
    p = at(sweep, 20.0)
    np.testing.assert_array_equal(p["attractor_count"].values, [0, 2, 5])
    np.testing.assert_allclose(p["attractor_fraction"].values, [0, 2 / 8, 5 / 8])
    assert int(p["unresolved_count"]) == 1 and float(p["unresolved_fraction"]) == 1 / 8
    assert int(p["coexistence"]) == 1 and int(p["states_found"]) == 2
    assert int(p["most_probable_attractor"]) == 2
    q = at(sweep, 22.0)
    np.testing.assert_array_equal(q["attractor_count"].values, [1, 0, 7])
    # the seed and the continuation step found n = 2: found, fraction 0, evidence kept
    np.testing.assert_array_equal(q["attractor_found"].values, [1, 1, 1])
    assert float(q["attractor_fraction"].sel(attractor="n2 2|2")) == 0.0
    assert float(q["attractor_E_t_over_nE1"].sel(attractor="n2 2|2")) == pytest.approx(1.0, rel=0.02)
    assert int(q["states_found"]) == 3


def test_each_replica_maps_to_its_state(sweep):
    np.testing.assert_array_equal(at(sweep, 20.0)["replica_attractor"].values, [2, 2, 2, 2, 2, 1, 1, -1])
    np.testing.assert_array_equal(at(sweep, 22.0)["replica_attractor"].values, [2] * 7 + [0])


def test_state_evidence_is_the_master_equation_and_the_locked_phase(sweep):
    p = at(sweep, 20.0)
    assert float(p["attractor_E_t_over_nE1"].sel(attractor="n3 3|3")) == pytest.approx(1.0, rel=0.01)
    np.testing.assert_allclose(p["attractor_mean_impact_phase"].sel(attractor="n3 3|3").values,
                               [0.77, 0.27], atol=0.003)
    assert np.isnan(float(p["attractor_E_t"].sel(attractor=DISORDERED)))


def test_continuation_branch(sweep):
    up = sweep["branch_attractor"].sel(direction="up", phi=0.5, N=3, f=50.0)
    np.testing.assert_array_equal(up.values, [-1, 1])
    assert np.isnan(float(sweep["branch_n_resonant"].sel(direction="down", Gamma=22.0, phi=0.5, N=3, f=50.0)))


def test_wilson_interval_against_known_values():
    # 5 of 8 at 95 %: (0.3057, 0.8632) (the score interval, e.g. Agresti & Coull 1998)
    low, high = wilson_interval(5, 8)
    assert low == pytest.approx(0.30574, abs=1e-4) and high == pytest.approx(0.86316, abs=1e-4)
    assert wilson_interval(0, 8)[0] == 0.0 and wilson_interval(8, 8)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_labels():
    assert state_label(0, [1, 1], [0.9, 0.9]) == DISORDERED
    assert state_label(3, [3, 3], [0.95, 0.81]) == "n3 3|3"
    assert state_label(1, [1, 2], [0.6, 0.9]) == "n1 ~|2"
    assert label_order(["n3 3|3", DISORDERED, "n1 ~|~", "n3 ~|3", "n10 10|10"]) == [
        DISORDERED, "n1 ~|~", "n3 3|3", "n3 ~|3", "n10 10|10"]


def test_a_run_in_its_transient_at_the_end_is_unresolved():
    scene = synthetic_scene(N=3)
    s = summary_of(scene, LATE_SWITCH, seed=3)
    assert not run_outcome(s).resolved
    assert run_outcome(s, min_state_periods=20).label == "n3 3|3"


def test_mode_probabilities_sum_fractions_by_mode(sweep):
    from granpipe.analysis.states import mode_probabilities

    p = mode_probabilities(sweep).sel(phi=0.5, N=3, f=50.0)
    # N = 3: n = 2 is PRM, n = 3 CRM; Gamma 20: 2/8 PRM, 5/8 CRM, 1/8 unresolved
    np.testing.assert_allclose(p.sel(Gamma=20.0).values, [0.0, 2 / 8, 5 / 8])
    np.testing.assert_allclose(p.sel(Gamma=22.0).values, [1 / 8, 0.0, 7 / 8])
    assert list(p["mode"].values) == ["NRM", "PRM", "CRM"]


def test_n_probabilities_and_the_paper_protocol(sweep):
    from granpipe.analysis.states import n_probabilities, paper_protocol_n

    p = n_probabilities(sweep).sel(phi=0.5, N=3, f=50.0)
    np.testing.assert_allclose(p.sel(Gamma=20.0).values, [0, 0, 2 / 8, 5 / 8])
    np.testing.assert_array_equal(paper_protocol_n(sweep).sel(phi=0.5, N=3, f=50.0).values, [3, 3])


def test_the_count_rule_is_carried_beside_the_energy_rule(sweep):
    p = at(sweep, 20.0)
    np.testing.assert_array_equal(p["replica_n_resonant_count"].values, [3, 3, 3, 3, 3, 2, 2, -1])
    assert int(p["rules_disagree"]) == 0


def test_the_table_records_where_its_replicas_were_read_and_the_answer_quotes_it(sweep):
    """The replicas' analysis window (every summary's ``analysis_window``): its end is the
    period a start's state is counted at, which the captions and the answer name."""
    from granpipe.analysis.answer import answer

    assert list(sweep.attrs["replica_analysis_window"]) == [100, 600]
    assert answer(sweep)["read_at_period"] == 600
    # replicas read over different windows share no one period: none is claimed
    scene = synthetic_scene(N=3, Gamma=20.0)
    other = summary_of(scene, LOCKED3, seed=1, replica=1)
    other.attrs["analysis_window"] = [500, 600]
    mixed = aggregate_states([summary_of(scene, LOCKED3, seed=2, replica=0), other])
    assert "replica_analysis_window" not in mixed.attrs and answer(mixed)["read_at_period"] is None


def test_the_starts_are_measured_against_the_long_runs_occupation(sweep):
    """At Gamma 20 the resolved starts are n = 2 in 2 of 7 and n = 3 in 5 of 7 (one
    unresolved, left out); against an occupation of 1/2 each the distance is
    (|2/7 - 1/2| + |5/7 - 1/2|) / 2 = 3/14. Gamma 22 has no long runs: not compared."""
    import xarray as xr

    from granpipe.analysis.occupation import snapshot_noise, starts_against_occupation

    share = np.array([[[[[0.0, 0.0, 1.0, 1.0]]]]])    # unnormalised: the function normalises
    occ = xr.Dataset({"occupation": (("Gamma", "phi", "N", "f", "level"), share)},
                     coords={"Gamma": [20.0], "phi": [0.5], "N": [3], "f": [50.0], "level": np.arange(4)})
    far = starts_against_occupation(sweep, occ, 3)
    np.testing.assert_array_equal(far["Gamma"], [20.0])
    np.testing.assert_allclose(far["distance"], [3 / 14])
    np.testing.assert_allclose(far["noise"], [snapshot_noise(7, np.array([0, 0, 0.5, 0.5]))])
    assert starts_against_occupation(sweep, occ, 5)["Gamma"].size == 0
