"""Figs. 10 and 11 and their captions, from a synthetic occupation Dataset
(tests/test_occupation.py's hopping series)."""

import matplotlib

matplotlib.use("agg")

import math

import numpy as np
import pytest
from matplotlib.text import Text

from granpipe import report
from granpipe.figures import fig10_occupation, fig11_residence, save
from test_answer import states  # noqa: F401 (the synthetic state table, a fixture)
from test_occupation import synthetic_occupation


@pytest.fixture(scope="module")
def occ():
    return synthetic_occupation()


def test_fig10_stacks_the_occupation_of_each_level(occ, tmp_path):
    at = {"phi": 0.5, "N": 5, "f": 50.0}
    a = fig10_occupation.panel_arrays(occ, at)
    np.testing.assert_array_equal(a["Gamma"], [17, 19, 21, 25])
    assert a["occupation"].shape == (4, 6)
    fig = fig10_occupation.plot(occ)
    titles = [ax.get_title() for ax in fig.axes[:2]]
    assert titles == ["N = 3 (3 runs of 6000 periods)", "N = 5 (3 runs of 6000 periods)"]
    ax = fig.axes[1]
    # stacked: the top edge of the last level's area is the summed occupation
    top = ax.collections[5].get_paths()[0].vertices[:, 1].max()
    assert top == pytest.approx(np.max(a["occupation"].sum(axis=1)))
    dots = [line for line in ax.get_lines() if line.get_marker() == "o"][0]
    np.testing.assert_allclose(dots.get_ydata(), a["mean_level"] / 5)
    crosses = [line for line in ax.get_lines() if line.get_marker() == "x"][0]
    gamma, y = fig10_occupation.paper_marks(a)
    np.testing.assert_allclose(crosses.get_ydata(), y)
    save(fig, tmp_path / "fig10.pdf", tmp_path / "fig10.png")
    assert (tmp_path / "fig10.png").stat().st_size > 0 and (tmp_path / "fig10.pdf").stat().st_size > 0


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize("module", [fig10_occupation, fig11_residence], ids=["fig10", "fig11"])
@pytest.mark.parametrize("ns", [(3,), (3, 5), (2, 3, 4, 5)], ids=["1 panel", "2 panels", "4 panels"])
def test_title_and_legend_lie_inside_the_figure_clear_of_the_panels(module, ns):
    """Drawn as saved without the workflow's `savefig.bbox: tight` (which grows the picture
    around whatever sticks out and leaves the panel a strip in the middle): at one and two
    panels (config/smoke.yaml has one N) the title and the five-column legend were wider
    than the figure; a legend in one tall column squeezed the panel until its y label
    reached into the title."""
    occ = synthetic_occupation(ns=ns, gammas=(17.0, 21.0), runs=2, periods=2000)
    fig = module.plot(occ)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    inside = fig.bbox.padded(1.0)        # a pixel of rounding
    (title,) = [child for child in fig.get_children()
                if isinstance(child, Text) and child.get_text() == fig.get_suptitle() != ""]
    (legend,) = fig.legends
    boxes = {"title": title.get_window_extent(renderer), "legend": legend.get_window_extent(renderer)}
    for name, box in boxes.items():
        assert inside.x0 <= box.x0 and box.x1 <= inside.x1 and inside.y0 <= box.y0 and box.y1 <= inside.y1, name
        for ax in fig.axes:
            assert not _overlap(box, ax.get_tightbbox(renderer)), (name, ax.get_title())
    assert not _overlap(boxes["title"], boxes["legend"])


def test_paper_marks_sit_in_the_middle_of_their_level():
    a = {"Gamma": np.array([1.0, 2.0]), "occupation": np.array([[0.2, 0.5, 0.3], [0.0, 0.4, 0.6]]),
         "paper_level": np.array([1.0, 2.0])}
    gamma, y = fig10_occupation.paper_marks(a)
    np.testing.assert_allclose(y, [0.45, 0.7])


def test_fig11_draws_residences_bounds_and_the_two_time_scales(occ, tmp_path):
    fig = fig11_residence.plot(occ)
    ax = fig.axes[1]
    assert ax.get_yscale() == "log"
    flat = sorted(line.get_ydata()[0] for line in ax.get_lines() if len(set(line.get_ydata())) == 1
                  and line.get_xdata()[0] == 0)
    assert flat == [300.0, 6000.0]      # the continuation step and one run
    at = {"phi": 0.5, "N": 5, "f": 50.0}
    p = fig11_residence.level_points(occ, at, 2)
    tau = occ["residence_time"].sel(level=2, **at).values
    np.testing.assert_allclose(np.sort(p["tau"]), np.sort(tau[np.isfinite(tau)]))
    save(fig, tmp_path / "fig11.pdf", tmp_path / "fig11.png")


def test_captions_carry_the_numbers(occ):
    text = report.fig10_numbers(occ)
    assert "N = 5 (3 runs of 6000 periods a point)" in text
    g21 = occ.sel(Gamma=21.0, phi=0.5, N=5, f=50.0)
    assert f"mean n {report.number(float(g21['mean_level']), 3)}" in text
    text = report.fig11_numbers(occ)
    rates = occ["switch_rate"].sel(phi=0.5, N=5, f=50.0).values
    assert f"{report.number(rates.min(), 2)} to {report.number(rates.max(), 2)} switches per 1000 periods" in text
    assert "continuation step is 300 periods" in text


def test_captions_set_the_paper_s_protocol_against_the_long_runs(occ):
    text = report.fig10_numbers(occ)
    one = occ.sel(phi=0.5, N=5, f=50.0)
    paper = one["paper_protocol_level"].values
    top = np.argmax(np.nan_to_num(one["occupation"].values), axis=1)
    assert f"most occupied level at {int((paper == top).sum())} of 4 Gammas" in text
    g21 = one.sel(Gamma=21.0)
    low, high = float(g21["mean_level_low"]), float(g21["mean_level_high"])
    assert low < float(g21["mean_level"]) < high
    assert f"[{report.number(low, 3)}, {report.number(high, 3)}]" in text
    text = report.fig11_numbers(occ)
    worst = float(one["switch_rate"].max())
    gamma = float(one["Gamma"].values[int(np.argmax(one["switch_rate"].values))])
    assert (f"N = 5: residence" in text and f"metastable: a run of the paper's 1000 periods expects "
            f"{report.number(worst, 2)} switches at most (Gamma {gamma:g})") in text


def test_a_chain_that_never_switches_has_attractors():
    from test_occupation import records, run_states
    from granpipe.analysis import occupation

    rng = np.random.default_rng(3)
    long_runs = [run_states(*records(rng, np.full(20_000, 2)), n_grains=3) for _ in range(2)]
    short_runs = [run_states(*records(rng, np.full(4000, 2)), n_grains=3) for _ in range(2)]
    occ = occupation.occupation_dataset({(20.0, 0.5, 3, 50.0): long_runs}, draws=20)
    text = report.fig11_numbers(occ)
    # no switch in 40,000 periods: the rate's 95 % bound is -ln(0.05) / 40,000 per period
    assert ("N = 3: no residence ended within a run; 0 to 0 switches per 1000 periods; effectively attractors: "
            f"a run of the paper's 1000 periods expects 0 switches at most (Gamma 20) (95 % bound "
            f"{report.number(1000 * math.log(20) / 40_000, 2)})") in text
    assert "no switch at Gamma 20 (lifetime > " in text
    # 8000 periods without a switch cannot tell a lifetime of 5000 periods from an attractor
    text = report.fig11_numbers(occupation.occupation_dataset({(20.0, 0.5, 3, 50.0): short_runs}, draws=20))
    assert "too few periods to tell attractors from metastable states" in text


def test_paper_against_occupation_counts_agreements_and_rare_levels():
    import xarray as xr

    def point(shares):
        return xr.Dataset({"occupation": ("level", np.array(shares, float))})
    pairs = [(17.0, 2, point([0.0, 0.1, 0.7, 0.2])), (19.0, 3, point([0.0, 0.0, 0.8, 0.2])),
             (21.0, 3, point([0.0, 0.0, 0.4, 0.6])), (23.0, -1, point([0.0, 0.0, 0.0, 1.0]))]
    text = report.paper_against_occupation(pairs, 3)
    assert text == ("the paper's n is the long runs' most occupied level at 2 of 3 Gammas; a level holding "
                    "under a quarter of their time at Gamma 19 (III, 20 % of the time)")


def test_the_dwell_is_set_against_the_time_weighted_median_residence(occ):
    assert report.weighted_median(np.array([100.0, 1000.0, 5000.0]), np.array([1.0, 3.0, 1.0])) == 1000.0
    assert report.weighted_median(np.array([100.0, 1000.0]), np.array([3.0, 1.0])) == 100.0
    one = occ.sel(phi=0.5, N=5, f=50.0)
    tau, weight = one["residence_time"].values, np.nan_to_num(one["time_in_level"].values)
    ok = np.isfinite(tau) & (weight > 0)
    median = report.weighted_median(tau[ok], weight[ok])
    line = report._dwell_line(occ, 5)
    assert f"time-weighted median residence of {report.number(median, 2)} periods" in line
    assert f"for {report.number(300 / median, 2)} of a lifetime" in line


def test_fig5_sets_each_point_s_n_against_the_long_runs(occ, states):  # noqa: F811
    import xarray as xr

    one = occ.sel(phi=0.5, N=5, f=50.0)
    top = np.argmax(np.nan_to_num(one["occupation"].values), axis=1)    # Gamma 17, 19, 21, 25
    n = np.array([[top[0]], [top[1] + 1], [2.0]], float)                  # the last: no long runs at 18
    sweep = xr.Dataset({"E_t_over_nE1": (("Gamma", "N"), np.ones((3, 1))), "n_resonant": (("Gamma", "N"), n)},
                       coords={"Gamma": [17.0, 19.0, 18.0], "N": [5]})
    text = report.fig5_numbers(sweep, states, occ)
    assert "N = 5: the paper's n is the long runs' most occupied level at 1 of 2 Gammas" in text
