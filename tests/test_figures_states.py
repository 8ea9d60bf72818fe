"""Figures built on coexisting states (Figs. 5-7 and 9), from synthetic state tables."""

import matplotlib

matplotlib.use("agg")

import numpy as np
import pytest

from granpipe.analysis.states import aggregate_states
from granpipe.figures import fig5_energy, fig6_phase_diagram_phi, fig7_phase_diagram_N, fig9_hysteresis
from test_analysis_states import DISORDERED_RUN, LOCKED2, LOCKED3, summary_of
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
    panels = {ax.get_title(): ax for ax in fig.axes}
    assert set(panels) == {"(a) N = 2", "(a) N = 3", "(b) energy per resonant grain, n > 0"}
    for n_grains in (2, 3):
        ax = panels[f"(a) N = {n_grains}"]
        crosses = [line for line in ax.get_lines() if line.get_marker() == "x"]
        assert len(crosses) == 1              # the paper's protocol
        expected = coexisting["replica_E_t"].sel(replica=0, phi=0.5, N=n_grains, f=50.0).values / n_grains**2 * 1e3
        np.testing.assert_allclose(crosses[0].get_ydata(), expected)
        # master equation: n = 1..N
        assert sum(line.get_linestyle() == "--" for line in ax.get_lines()) == n_grains
    # one collapse curve in (b)
    assert sum(line.get_linestyle() == "--" for line in panels["(b) energy per resonant grain, n > 0"].get_lines()) == 1


@pytest.fixture(scope="module")
def diagram():
    """N = 3 at f = 25 and 50 Hz over three Gammas: NRM (6 of 8), PRM (5 of 8, n = 2), CRM (all)."""
    plans = {16.0: [DISORDERED_RUN] * 6 + [LOCKED2] * 2, 20.0: [LOCKED2] * 5 + [LOCKED3] * 3,
             24.0: [LOCKED3] * 8}
    summaries = []
    for f in (25.0, 50.0):
        for gamma, plan in plans.items():
            scene = synthetic_scene(N=3, Gamma=gamma, f=f)
            summaries += [summary_of(scene, b, seed=r + int(gamma), replica=r) for r, b in enumerate(plan)]
    return aggregate_states(summaries)


def test_fig7_cells_show_the_most_probable_mode_and_its_probability(diagram):
    a = fig7_phase_diagram_N.panel_arrays(diagram, 0.5, 50.0)
    np.testing.assert_array_equal(a["index"], [[0, 1, 2]])
    np.testing.assert_allclose(a["probability"], [[6 / 8, 5 / 8, 1.0]])
    np.testing.assert_allclose(a["resonant"], [[2 / 8, 1.0, 1.0]])
    np.testing.assert_array_equal(a["states_found"], [[2, 2, 1]])
    np.testing.assert_array_equal(a["paper_mode"], [[0, 1, 2]])
    fig = fig7_phase_diagram_N.plot(diagram)
    assert len(fig.axes) == 2
    # per panel: one NRM | PRM edge (between Gamma 16 and 20) and one P(CRM) = 1/2 edge (20 | 24)
    segments = [s for c in fig.axes[0].collections if hasattr(c, "get_segments") for s in c.get_segments()]
    edges_y = sorted(round(s[0][1], 6) for s in segments)
    assert edges_y == [18.0, 18.0, 22.0, 22.0]     # probabilities, then the paper's protocol


def test_fig6_renders_the_most_probable_n(diagram):
    states = diagram.sel(f=[50.0])
    fig = fig6_phase_diagram_phi.plot(states)
    texts = sorted(t.get_text() for t in fig.axes[0].texts)
    assert texts == ["+", "+", "0", "II", "III"]


def test_fig7_panels_each_span_their_own_gamma_range():
    """f = 25 Hz simulated at Gamma 16 and 20 only, f = 50 Hz up to 24: each panel's y range
    is its own grid's (half a step beyond its ends), not the union of both."""
    plans = {16.0: [DISORDERED_RUN] * 2, 20.0: [LOCKED2] * 2, 24.0: [LOCKED3] * 2}
    summaries = []
    for f, gammas in ((25.0, (16.0, 20.0)), (50.0, (16.0, 20.0, 24.0))):
        for gamma in gammas:
            scene = synthetic_scene(N=3, Gamma=gamma, f=f)
            summaries += [summary_of(scene, b, seed=r + int(gamma), replica=r) for r, b in enumerate(plans[gamma])]
    fig = fig7_phase_diagram_N.plot(aggregate_states(summaries))
    assert fig.axes[0].get_ylim() == pytest.approx((14.0, 22.0))
    assert fig.axes[1].get_ylim() == pytest.approx((14.0, 26.0))
    assert "2 replicas a point" in fig._suptitle.get_text()


def test_plural_says_one_replica():
    from granpipe.wording import plural

    assert plural(1, "replica") == "1 replica"
    assert plural(2, "replica") == "2 replicas"
    assert plural(0, "run") == "0 runs"


def test_fig8_labels_of_neighbouring_settings_do_not_overlap():
    """32 and 40 steps a contact cost and err about the same: their labels take different places."""
    from granpipe.figures import fig8_accuracy_cost, new_figure

    fig, ax = new_figure(4.0, 3.0)
    ax.plot([2.2e-4, 2.3e-4, 1e-3], [2.0e-7, 2.2e-7, 1e-9], "o")
    ax.set_xscale("log")
    ax.set_yscale("log")
    items = [(2.2e-4, 2.0e-7, "32/contact", "r"), (2.3e-4, 2.2e-7, "40/contact", "r"), (1e-3, 1e-9, "64/contact", "r")]
    boxes = fig8_accuracy_cost.label_boxes(ax, items)
    (a, b, c) = boxes
    assert a[4] != b[4]                                   # the second moved
    overlap = a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
    assert not overlap
    assert c[4] == fig8_accuracy_cost.LABEL_OFFSETS_PT[0]  # a lone label keeps the first place


def long_runs_of(diagram_shares: dict, runs=2, periods=5000, n_grains=3, f=50.0):
    """An occupation Dataset as granpipe.analysis.occupation writes it, made by hand: at
    each Gamma the shares of levels 0..N (what is left, unresolved)."""
    import xarray as xr

    gammas = sorted(diagram_shares)
    share = np.array([diagram_shares[g] for g in gammas])[:, None, None, None, :]
    one = np.ones((len(gammas), 1, 1, 1))
    coords = {"Gamma": gammas, "phi": [0.5], "N": [n_grains], "f": [f], "level": np.arange(n_grains + 1)}
    dims = ("Gamma", "phi", "N", "f")
    return xr.Dataset({"occupation": (dims + ("level",), share), "runs": (dims, runs * one),
                       "run_periods": (dims, periods * one),
                       "switch_rate": (dims, np.array([0.0, 1.5, 0.25])[:, None, None, None]),
                       "no_switch": (dims, np.array([1.0, 0.0, 0.0])[:, None, None, None])}, coords)


LONG_RUNS = {16.0: [0.7, 0.2, 0.1, 0.0],      # level 0 (NRM) 70 % of the time
             20.0: [0.0, 0.3, 0.45, 0.15],    # level 2 (PRM) half of the resolved 90 %
             24.0: [0.0, 0.0, 0.6, 0.4]}      # level 2 (PRM), where every replica ends in CRM
"""Long runs of N = 3 at 50 Hz beside the replicas of ``diagram``."""


def test_fig7_shows_the_most_occupied_level_faded_by_its_share_beside_the_replicas(diagram):
    from matplotlib.collections import PatchCollection

    from granpipe.figures.phase_cells import faded

    occ = long_runs_of(LONG_RUNS)
    a = fig7_phase_diagram_N.occupation_arrays(occ, 0.5, 50.0)
    np.testing.assert_array_equal(a["level"], [[0, 2, 2]])
    np.testing.assert_array_equal(a["index"], [[0, 1, 1]])
    np.testing.assert_allclose(a["share"], [[0.7, 0.5, 0.6]])
    np.testing.assert_allclose(a["resonant"], [[0.3, 1.0, 1.0]])
    np.testing.assert_allclose(a["complete"], [[0.0, 0.15 / 0.9, 0.4]])
    fig = fig7_phase_diagram_N.plot(diagram, occupation=occ)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["f = 25 Hz: replicas at the run's end", "f = 25 Hz: long-run occupation",
                      "f = 50 Hz: replicas at the run's end",
                      "f = 50 Hz: most occupied level, 2 runs of 5000 periods"]
    assert fig.axes[1].texts[0].get_text() == "no long runs at this frequency"
    beside = fig.axes[3]
    assert [t.get_text() for t in beside.texts] == ["0", "2", "2"]
    cells = next(c for c in beside.collections if isinstance(c, PatchCollection))
    colours = fig7_phase_diagram_N.COLOURS
    expected = [faded(colours[0], 0.7), faded(colours[1], 0.5), faded(colours[1], 0.6)]
    np.testing.assert_allclose(cells.get_facecolors()[:, :3], expected)
    # the time share of any resonance crosses 1/2 between Gamma 16 and 20; complete resonance never
    segments = [s for c in beside.collections if hasattr(c, "get_segments") for s in c.get_segments()]
    assert sorted(round(s[0][1], 6) for s in segments) == [18.0]
    assert beside.get_ylim() == pytest.approx((14.0, 26.0))


def test_fig7_long_run_view_from_an_occupation_dataset_of_hopping_runs(diagram):
    """occupation_dataset's own output (synthetic hopping): each cell the argmax level."""
    from test_occupation import synthetic_occupation

    occ = synthetic_occupation(ns=(3, 5), gammas=(17.0, 21.0, 25.0))
    a = fig7_phase_diagram_N.occupation_arrays(occ, 0.5, 50.0)
    share = occ["occupation"].sel(phi=0.5, f=50.0, N=5, Gamma=21.0).values
    top = int(np.nanargmax(share))
    assert a["level"][1, 1] == top and a["share"][1, 1] == pytest.approx(share[top] / np.nansum(share))
    assert a["complete"][1, 1] == pytest.approx(share[5] / np.nansum(share))
    fig = fig7_phase_diagram_N.plot(diagram, occupation=occ)
    assert fig.axes[3].get_ylim() == pytest.approx((15.0, 27.0))


def test_fig7_caption_states_the_long_runs_numbers(diagram):
    from granpipe.report import fig7_numbers

    text = fig7_numbers(diagram, long_runs_of(LONG_RUNS))
    assert text.startswith(fig7_numbers(diagram))
    assert ("f = 50 Hz, 3 points, 2 runs of 5000 periods a point: the most occupied level holds 60 % of the "
            "time at the median point, under half at 0 points (least: N = 3, Gamma 20, n = 2 with 50 %); "
            "its mode is not the replicas' most probable one at 1 of 3 points; up to 1.5 switches per 1000 "
            "periods (N = 3, Gamma 20); no switch at 1 point") in text