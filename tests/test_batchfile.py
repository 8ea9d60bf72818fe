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


def test_a_file_defined_before_it_is_written_reads_back_as_xarray_writes_it(tmp_path, monkeypatch):
    """granpipe.datasets writes every variable after defining them all; xarray's
    to_netcdf order (each written as it is defined) gives the same file to read:
    values, attributes, encodings (chunks, filters, fill values, text as chars)."""
    from granpipe import datasets

    packed = batchfile.pack(RUNS, INDEX, "test").assign(flag=("run", np.array([True, False, True])))
    ours = write_netcdf(packed, tmp_path / "ours.nc")
    monkeypatch.setattr(datasets._DefineThenWrite, "set_variables", xr.backends.NetCDF4DataStore.set_variables)
    theirs = write_netcdf(packed, tmp_path / "theirs.nc")
    with xr.open_dataset(ours) as a, xr.open_dataset(theirs) as b:
        a.load(), b.load()
        assert list(a.variables) == list(b.variables)
        xr.testing.assert_identical(a.drop_attrs(deep=False), b.drop_attrs(deep=False))
        stamped = ("history", datasets.DIGEST_ATTRIBUTE)        # the time of writing, and a digest over it
        assert {k: v for k, v in a.attrs.items() if k not in stamped} == \
               {k: v for k, v in b.attrs.items() if k not in stamped}
        for name in a.variables:
            mine, expected = dict(a[name].encoding), dict(b[name].encoding)
            mine.pop("source"), expected.pop("source")
            assert repr(mine) == repr(expected), name       # repr: a NaN fill value equals itself
    back = open_dataset(ours)                                 # checksums and digest hold
    assert back["flag"].dtype == bool and list(back["flag"].values) == [True, False, True]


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


def impact_run(periods=30, transient=3, seed=0):
    """A run with impact rows and the per-period records they make (granpipe.simulate.impact_records)."""
    from granpipe.simulate import impact_records

    rng = np.random.default_rng(seed)
    period_s = 0.02
    t = np.sort(rng.uniform(transient * period_s, periods * period_s, 5 * periods))
    wall, force = rng.integers(0, 2, t.size).astype(np.int32), rng.random(t.size)
    made = impact_records(wall, t, force, period_s, 0, periods, transient)
    ds = xr.Dataset({"kinetic_energy": (("period",), rng.random(periods)),
                     "impact_wall": (("impact",), wall), "impact_time": (("impact",), t),
                     "impact_force": (("impact",), force),
                     "impact_period": (("impact",), made["impact_period"]),
                     "impact_phase": (("impact",), made["impact_phase"]),
                     **{n: (("period", "wall"), made[n])
                        for n in ("impact_count", "largest_impact_phase", "largest_impact_force")}},
                    coords={"period": np.arange(periods), "wall": ["left", "right"], "impact": np.arange(t.size)},
                    attrs={"derived_period_s": period_s, "N": 3})
    for name in ds.variables:
        ds[name].attrs.update(units="1", long_name=name)
    return ds


IMPACT_RUNS = {f"G20_r{r}": impact_run(seed=r) for r in range(3)}
IMPACT_INDEX = {name: {"Gamma": 20.0, "replica": r} for r, name in enumerate(IMPACT_RUNS)}


def test_records_keep_every_per_period_variable_bit_for_bit_and_say_the_rows_are_absent(tmp_path):
    import netCDF4

    rows = write_netcdf(batchfile.pack(IMPACT_RUNS, IMPACT_INDEX, "test"), tmp_path / "rows.nc")
    records = write_netcdf(batchfile.pack(IMPACT_RUNS, IMPACT_INDEX, "test", impacts="records"),
                           tmp_path / "records.nc")
    packed = open_dataset(records)
    assert "impact" not in packed.dims and batchfile.IMPACT_ROWS_ATTR in packed.attrs
    assert batchfile.IMPACT_ROWS_ATTR not in open_dataset(rows).attrs
    with netCDF4.Dataset(records) as nc:
        assert nc.variables["impact_count"].dtype == np.int8         # -1 .. a few impacts a period
    views = dict(zip(batchfile.run_names(packed), batchfile.run_views(packed)))
    for name, original in IMPACT_RUNS.items():
        back = batchfile.open_run(records, name)
        per_impact = [n for n, v in original.variables.items() if "impact" in v.dims]
        xr.testing.assert_identical(back.drop_attrs(deep=False), original.drop_vars(per_impact).drop_attrs(deep=False))
        assert back.attrs == {**original.attrs, batchfile.IMPACT_ROWS_ATTR: back.attrs[batchfile.IMPACT_ROWS_ATTR]}
        assert all(n in back.attrs[batchfile.IMPACT_ROWS_ATTR] for n in per_impact)
        xr.testing.assert_identical(batchfile.open_run(rows, name), original)     # rows: as before
        count = views[name]["impact_count"]
        assert count.dtype == np.int32 and np.array_equal(count.values, original["impact_count"].values)
        (asked,) = batchfile.open_runs([batchfile.reference(records, name)], variables=["impact_count"])
        assert asked["impact_count"].dtype == np.int32 and "granpipe_stored_as" not in asked["impact_count"].attrs


def test_records_take_under_half_the_rows_room(tmp_path):
    """~5 impacts a period: 78 B a period of rows against 18 B of records (issue 19)."""
    long = {name: impact_run(periods=4000, seed=r).drop_vars("kinetic_energy") for r, name in enumerate(IMPACT_RUNS)}
    sizes = [write_netcdf(batchfile.pack(long, IMPACT_INDEX, "t", impacts=how), tmp_path / f"{how}.nc").stat().st_size
             for how in ("rows", "records")]
    assert sizes[1] < sizes[0] / 2, sizes


def test_a_run_packed_again_without_rows_keeps_saying_so_and_bad_storage_is_refused():
    once = batchfile.unpack(batchfile.pack(IMPACT_RUNS, IMPACT_INDEX, "t", impacts="records"), "G20_r1")
    twice = batchfile.unpack(batchfile.pack({"G20_r1": once}, {"G20_r1": IMPACT_INDEX["G20_r1"]}, "t",
                                            impacts="records"), "G20_r1")
    xr.testing.assert_identical(twice, once)
    with pytest.raises(ValueError, match="impacts = 'none'"):
        batchfile.pack(IMPACT_RUNS, IMPACT_INDEX, "t", impacts="none")


def test_the_smallest_integer_type_holds_the_counts():
    assert batchfile._smallest_int(np.array([-1, 127])).dtype == np.int8
    assert batchfile._smallest_int(np.array([-1, 128])).dtype == np.int16
    assert batchfile._smallest_int(np.array([0, 40000])).dtype == np.int32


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
    xr.testing.assert_identical(found["k1"]["run"].to_dataset(), RUNS["G20_r0"])
    xr.testing.assert_identical(found["k1"]["summary"].to_dataset(), RUNS["G20_r2"])


def test_a_view_offers_each_variable_as_the_run_holds_it():
    packed = batchfile.pack(RUNS, INDEX, "test")
    for view, (name, original) in zip(batchfile.run_views(packed), RUNS.items()):
        assert view.attrs == {k: (list(v) if isinstance(v, tuple) else v) for k, v in original.attrs.items()}
        assert set(view) == set(original.variables)
        for variable in original.variables:
            np.testing.assert_array_equal(view[variable].values, original[variable].values)
        assert int(view["final_period"]) == int(original["final_period"])
