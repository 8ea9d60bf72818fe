"""Figs. 10 and 11 and their captions, from a synthetic occupation Dataset
(tests/test_occupation.py's hopping series)."""

import matplotlib

matplotlib.use("agg")

import numpy as np
import pytest

from granpipe import report
from granpipe.figures import fig10_occupation, fig11_residence, save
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
