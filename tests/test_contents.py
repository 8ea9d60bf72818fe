"""What a batch job carries instead of Datasets (granpipe.variables.Contents) is
the Dataset's content: the same variables, in the same order, and the same
batch files, bit for bit."""

import numpy as np
import pytest
import xarray as xr

from granpipe import batchfile
from granpipe.analysis import summarize_run
from granpipe.analysis.summary import summary_contents
from granpipe.scene import Scene
from granpipe.simulate import simulate, simulate_contents
from granpipe.variables import Contents, make_contents

SCENE = Scene.from_dict({"grains": {"N": 3}, "drive": {"Gamma": 20.0, "frequency_Hz": 50.0},
                         "integration": {"periods": 60, "transient_periods": 10}})
WINDOWS = {"window": (30, 60), "energy_window": (50, 60)}


@pytest.fixture(scope="module")
def run_pair():
    """One run as Contents and the same run as simulate's Dataset."""
    return simulate_contents(SCENE, progress=False), simulate(SCENE, progress=False)


def _assert_same_content(contents: Contents, ds: xr.Dataset) -> None:
    assert list(contents.variables) == list(ds.variables)          # a file's variable order
    assert set(contents.coords) == set(ds.coords) and set(contents.data_vars) == set(ds.data_vars)
    assert contents.sizes == dict(ds.sizes) and contents.attrs.keys() == ds.attrs.keys()
    for name, var in ds.variables.items():
        mine = contents[name]
        assert mine.dims == var.dims and mine.dtype == var.dtype and mine.attrs == var.attrs, name
        np.testing.assert_array_equal(mine.values, var.values, err_msg=name)


def test_a_run_and_its_summary_hold_what_their_datasets_hold(run_pair):
    contents, ds = run_pair
    assert {k: v for k, v in contents.attrs.items() if k != "wall_clock_s"} == \
           {k: v for k, v in ds.attrs.items() if k != "wall_clock_s"}
    _assert_same_content(contents, ds)
    summary = summary_contents(contents, **WINDOWS, scene=SCENE)
    expected = summarize_run(ds, **WINDOWS)
    _assert_same_content(summary, expected)
    assert {k: v for k, v in summary.attrs.items() if k != "wall_clock_s"} == \
           {k: v for k, v in expected.attrs.items() if k != "wall_clock_s"}
    xr.testing.assert_identical(summary.to_dataset(), expected)


def test_a_batch_packed_from_contents_is_the_batch_packed_from_datasets(run_pair, tmp_path):
    contents, ds = run_pair
    ds = ds.assign_attrs(wall_clock_s=contents.attrs["wall_clock_s"])
    index = {"a": {"replica": 0}, "b": {"replica": 1}}
    from_contents = batchfile.pack({"a": contents, "b": contents.drop_vars(["kinetic_energy", "episode_end"])}, index, "t")
    from_datasets = batchfile.pack({"a": ds, "b": ds.drop_vars(["kinetic_energy", "episode_end"])}, index, "t")
    xr.testing.assert_identical(from_contents, from_datasets)
    assert list(from_contents.variables) == list(from_datasets.variables)


def test_a_continued_run_continues_from_contents_as_from_its_dataset(run_pair):
    contents, ds = run_pair
    later = SCENE.replace(drive={"Gamma": 21.0}, integration={"periods": 5, "transient_periods": 0})
    a, b = simulate_contents(later, progress=False, continue_from=contents), simulate(later, progress=False,
                                                                                       continue_from=ds)
    np.testing.assert_array_equal(a["final_x"].values, b["final_x"].values)
    assert a.attrs["continued_from_digest"] == b.attrs["continued_from_digest"]


def test_contents_refuse_what_a_dataset_refuses():
    with pytest.raises(KeyError, match="not in the granpipe registry"):
        make_contents({"no_such_variable": np.zeros(3)}, {}, {})
    with pytest.raises(ValueError, match="needs dims"):
        make_contents({"energy_start": np.zeros((3, 2))}, {}, {})
    with pytest.raises(ValueError, match="cannot be found"):
        make_contents({"energy_start": np.zeros(3)}, {}, {}).drop_vars(["x"])
    with pytest.raises(ValueError, match="dim 'period' has size 4"):
        make_contents({"energy_start": np.zeros(3)}, {"period": np.arange(4)}, {})


def test_a_checkpoint_gives_back_the_run_and_summary_it_kept(run_pair, tmp_path):
    """Registered variables' attributes are not written (the registry gives them back);
    everything else comes back as it was, scalars and text included."""
    contents, _ = run_pair
    summary = summary_contents(contents, **WINDOWS, scene=SCENE)
    summary.variables["mode"].attrs["note"] = "not the registry's"
    batchfile.save_checkpoint(tmp_path, "k", {"run": contents, "summary": summary})
    back = batchfile.load_checkpoints(tmp_path)["k"]
    for kept, original in ((back["run"], contents), (back["summary"], summary)):
        xr.testing.assert_identical(kept.to_dataset(), original.to_dataset())
    assert back["summary"]["mode"].attrs["note"] == "not the registry's"


def _largest_by_sorting(row, wall, force, phase, periods):
    """The rule as first written: a stable sort by force, the largest assigned last."""
    largest_force, largest_phase = np.full((periods, 2), np.nan), np.full((periods, 2), np.nan)
    order = np.argsort(force, kind="stable")
    largest_force[row[order], wall[order]] = force[order]
    largest_phase[row[order], wall[order]] = phase[order]
    return largest_force, largest_phase


@pytest.mark.parametrize("seed", range(6))
def test_each_periods_largest_impact_is_the_one_a_stable_sort_leaves_last(seed):
    """Random impacts in time order, with tied forces (a coarse grid of values) and
    empty periods: the same forces and phases, bit for bit, ties going to the later."""
    from granpipe.simulate import _largest_per_period

    rng = np.random.default_rng(seed)
    n, periods = int(rng.integers(0, 400)), 60
    row = np.sort(rng.integers(0, periods, n))
    wall = rng.integers(0, 2, n)
    force = rng.integers(1, 4, n) * 0.5            # ties in most cells
    phase = rng.random(n)
    for mine, theirs in zip(_largest_per_period(row, wall, force, phase, periods),
                            _largest_by_sorting(row, wall, force, phase, periods)):
        np.testing.assert_array_equal(mine, theirs)
    with pytest.raises(ValueError, match="time order"):
        _largest_per_period(np.array([3, 1]), np.array([0, 0]), np.ones(2), np.zeros(2), periods)
