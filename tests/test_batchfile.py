"""A batch of runs as one dataset (granpipe.batchfile): every run comes back as it was."""

import numpy as np
import pytest
import xarray as xr

from granpipe import batchfile
from granpipe.datasets import open_dataset, write_netcdf


def run(n_impacts, periods=4, trajectory=None, start=0, name_attr=1.5):
    """A run-like dataset: per-period rows (coordinates from ``start``), ragged impacts,
    an optional trajectory, scalars, text, and attributes of every kind."""
    rng = np.random.default_rng(n_impacts)
    data = {"energy_start": (("period",), rng.random(periods)),
            "impact_count": (("period", "wall"), rng.integers(0, 3, (periods, 2))),
            "impact_time": (("impact",), rng.random(n_impacts)),
            "final_x": (("grain",), rng.random(3)),
            "final_period": ((), np.int64(periods)),
            "state_mode": (("state",), np.array(["NRM", "PRM II"][: 1 + n_impacts % 2]))}
    coords = {"period": np.arange(start, start + periods), "wall": ["left", "right"],
              "impact": np.arange(n_impacts), "grain": np.arange(3)}
    if trajectory:
        data["x"] = (("time", "grain"), rng.random((trajectory, 3)))
        coords["time"] = np.linspace(0, 1, trajectory)
    ds = xr.Dataset(data, coords=coords, attrs={"Gamma": 20.0, "N": 3, "scene": '{"a": 1}', "ratio": name_attr,
                                                "window": [2, 4]})
    for name in ds.variables:
        ds[name].attrs.update(units="1", long_name=name)
    return ds


RUNS = {"G20_r0": run(5, trajectory=7), "G20_r1": run(0), "G20_r2": run(3, periods=6, start=4)}
INDEX = {name: {"Gamma": 20.0, "replica": r} for r, name in enumerate(RUNS)}


def test_every_run_comes_back_bit_for_bit_through_a_file(tmp_path):
    path = write_netcdf(batchfile.pack(RUNS, INDEX, "test"), tmp_path / "batch.nc")
    packed = open_dataset(path)
    assert packed.sizes["run"] == 3 and packed.sizes["impact"] == 8       # ragged: 5 + 0 + 3 rows
    assert packed["energy_start"].dims == ("period",)                     # periods differ: ragged too
    assert packed["final_x"].dims == ("run", "grain")                     # stacked beside the runs
    for name, original in RUNS.items():
        back = batchfile.open_run(path, name)
        xr.testing.assert_identical(back, original)


def test_text_is_stored_as_compressed_checksummed_characters_and_reads_back_as_numpy_str(tmp_path):
    """granpipe.datasets.TEXT: variable-length strings sit in a heap that no filter
    compresses (run_meta, ~4.5 kB of JSON a run, was most of a summaries file)."""
    import netCDF4

    meta = {f"G20_r{r}": run(3).assign_attrs(scene='{"long": "' + "x" * 4000 + f'", "r": {r}}}') for r in range(16)}
    index = {name: {"Gamma": 20.0, "replica": r} for r, name in enumerate(meta)}
    path = write_netcdf(batchfile.pack(meta, index, "test"), tmp_path / "batch.nc")
    short = {name: ds.assign_attrs(scene="{}") for name, ds in meta.items()}
    without = write_netcdf(batchfile.pack(short, index, "test"), tmp_path / "short.nc")
    assert path.stat().st_size - without.stat().st_size < 16 * 4000 / 10   # 64 kB of text, compressed
    with netCDF4.Dataset(path) as nc:
        for name in ("run_meta", "state_mode", "run", "wall"):
            assert nc.variables[name].dtype == "S1", name
            assert nc.variables[name].filters()["zlib"] and nc.variables[name].filters()["fletcher32"], name
    packed = open_dataset(path)
    assert packed["state_mode"].dtype.kind == "U" and packed["run"].dtype.kind == "U"
    for name, original in meta.items():
        xr.testing.assert_identical(batchfile.open_run(path, name), original)


def test_a_run_without_a_variable_comes_back_without_it():
    back = batchfile.unpack(batchfile.pack(RUNS, INDEX, "test"), "G20_r1")
    assert "x" not in back and "time" not in back.dims


def test_only_the_asked_variables(tmp_path):
    path = write_netcdf(batchfile.pack(RUNS, INDEX, "test"), tmp_path / "batch.nc")
    (back,) = batchfile.open_runs([batchfile.reference(path, "G20_r0")], variables=["final_x"])
    assert set(back.data_vars) == {"final_x"} and set(back.coords) == {"grain"}


def test_a_reference_reads_the_file_once(tmp_path, monkeypatch):
    path = write_netcdf(batchfile.pack(RUNS, INDEX, "test"), tmp_path / "batch.nc")
    opened = []
    real = xr.open_dataset
    monkeypatch.setattr(xr, "open_dataset", lambda *a, **k: opened.append(a) or real(*a, **k))
    batchfile._LOADED.clear()
    for name in RUNS:
        open_dataset(f"{path}::{name}")
    assert len(opened) == 1


def test_select_by_index_and_clear_errors():
    packed = batchfile.pack(RUNS, INDEX, "test")
    assert batchfile.select(packed, Gamma=20, replica=2) == "G20_r2"
    with pytest.raises(KeyError, match="3 runs of the batch match Gamma = 20"):
        batchfile.select(packed, Gamma=20)
    with pytest.raises(KeyError, match="no field 'phi'"):
        batchfile.select(packed, phi=0.5)
    with pytest.raises(KeyError, match="no run 'G21_r0'"):
        batchfile.unpack(packed, "G21_r0")


def test_checkpoints_round_trip_and_a_damaged_one_is_skipped(tmp_path):
    batchfile.save_checkpoint(tmp_path, "k1", {"run": RUNS["G20_r0"], "summary": RUNS["G20_r2"]})
    flipped = bytearray(batchfile.save_checkpoint(tmp_path, "k2", {"run": RUNS["G20_r1"]}).read_bytes())
    flipped[-5] ^= 0x01                                     # one bit of the data
    (tmp_path / "k2.ckpt").write_bytes(bytes(flipped))
    cut = batchfile.save_checkpoint(tmp_path, "k3", {"run": RUNS["G20_r1"]})
    cut.write_bytes(cut.read_bytes()[:40])
    found = batchfile.load_checkpoints(tmp_path)
    assert set(found) == {"k1"}
    xr.testing.assert_identical(found["k1"]["run"], RUNS["G20_r0"])
    xr.testing.assert_identical(found["k1"]["summary"], RUNS["G20_r2"])


def test_a_view_offers_each_variable_as_the_run_holds_it():
    packed = batchfile.pack(RUNS, INDEX, "test")
    for view, (name, original) in zip(batchfile.run_views(packed), RUNS.items()):
        assert view.attrs == {k: (list(v) if isinstance(v, tuple) else v) for k, v in original.attrs.items()}
        assert set(view) == set(original.variables)
        for variable in original.variables:
            np.testing.assert_array_equal(view[variable].values, original[variable].values)
        assert int(view["final_period"]) == int(original["final_period"])
