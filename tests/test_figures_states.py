"""Figures built on coexisting states (Figs. 5-7 and 9), from synthetic state tables."""

import matplotlib

matplotlib.use("agg")

import numpy as np
import pytest

from granpipe.analysis.states import aggregate_states
from granpipe.figures import fig5_energy, fig9_hysteresis
from test_analysis_states import LOCKED2, LOCKED3, summary_of
from test_analysis_synthetic import synthetic_scene

GAMMAS = (16.0, 18.0, 20.0, 22.0)
UP = (LOCKED2, LOCKED2, LOCKED2, LOCKED3)
DOWN = (LOCKED3, LOCKED3, LOCKED2, LOCKED3)


@pytest.fixture(scope="module")
def branches():
    summaries = []
    for i, gamma in enumerate(GAMMAS):
        scene = synthetic_scene(N=3, Gamma=gamma)
        for direction, plan in (("up", UP), ("down", DOWN)):
            summaries.append(summary_of(scene, plan[i], seed=10 * i + len(direction),
                                        start_origin="continuation", direction=direction))
    return aggregate_states(summaries)


def test_the_sweeps_disagree_where_they_end_in_different_states(branches):
    apart = fig9_hysteresis.disagreement(branches, {"phi": 0.5, "N": 3, "f": 50.0})
    np.testing.assert_array_equal(apart, [True, True, False, False])


def test_fig9_draws_both_branches_and_shades_their_disagreement(branches):
    fig = fig9_hysteresis.plot(branches)
    ax_n, ax_e = fig.axes[0], fig.axes[1]
    lines = {line.get_label(): line for line in ax_n.get_lines()}
    np.testing.assert_array_equal(lines["sweep up"].get_ydata(), [2, 2, 2, 3])
    np.testing.assert_array_equal(lines["sweep down"].get_ydata(), [3, 3, 2, 3])
    # one shaded band per disagreeing Gamma, from half a step before to half a step after
    bands = [p for p in ax_n.patches]
    assert len(bands) == 2
    x = sorted(b.get_x() for b in bands)
    assert x == pytest.approx([15.0, 17.0])
    # energies are E_t / N^2 in mJ
    e_up = {line.get_label(): line for line in ax_e.get_lines()}["sweep up"].get_ydata()
    expected = branches["branch_E_t"].sel(direction="up", phi=0.5, N=3, f=50.0).values / 9 * 1e3
    np.testing.assert_allclose(e_up, expected)


@pytest.fixture(scope="module")
def coexisting():
    """N = 2 and 3 at two Gammas: replicas split 6 / 2 between n = 2 and n = 3 (N = 3), with a
    seed finding n = 2 at Gamma 22 where no replica did; both sweeps."""
    summaries = []
    for gamma in (20.0, 22.0):
        for N, plan in ((2, [LOCKED2] * 8), (3, [LOCKED3] * 6 + [LOCKED2] * 2 if gamma == 20.0 else [LOCKED3] * 8)):
            scene = synthetic_scene(N=N, Gamma=gamma)
            for r, blocks in enumerate(plan):
                summaries.append(summary_of(scene, blocks, seed=r + 31 * N, replica=r))
            for direction in ("up", "down"):
                summaries.append(summary_of(scene, plan[0], seed=5, start_origin="continuation",
                                            direction=direction))
        summaries.append(summary_of(synthetic_scene(N=3, Gamma=22.0), LOCKED2, seed=9, start_origin="seed"))
    return aggregate_states(summaries)


def test_fig5_state_points_carry_their_fractions(coexisting):
    pts = fig5_energy.state_points(coexisting, {"phi": 0.5, "N": 3, "f": 50.0})
    order = np.lexsort((pts["n"], pts["Gamma"]))
    np.testing.assert_array_equal(pts["Gamma"][order], [20, 20, 22, 22])
    np.testing.assert_array_equal(pts["n"][order], [2, 3, 2, 3])
    np.testing.assert_allclose(pts["fraction"][order], [0.25, 0.75, 0.0, 1.0])
    areas = fig5_energy.marker_areas(pts["fraction"][order])
    assert areas[1] == pytest.approx(3 * areas[0]) and areas[2] == fig5_energy.AREA_SEEN


def test_fig5_renders_states_sweeps_and_the_paper_protocol(coexisting):
    fig = fig5_energy.plot(coexisting)
    ax = fig.axes[0]
    crosses = [line for line in ax.get_lines() if line.get_marker() == "x"]
    assert len(crosses) == 2              # the paper's protocol, one per N
    expected = coexisting["replica_E_t"].sel(replica=0, phi=0.5, N=3, f=50.0).values / 9 * 1e3
    assert any(np.allclose(line.get_ydata(), expected) for line in crosses)
    # master equation: n = 1..N for each N (2 + 3 lines) in (a), one collapse curve in (b)
    assert sum(line.get_linestyle() == "--" for line in ax.get_lines()) == 5
    assert sum(line.get_linestyle() == "--" for line in fig.axes[1].get_lines()) == 1
