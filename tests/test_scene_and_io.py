"""Scene round trips, derived quantities against hand values, atomic netCDF I/O."""

import json
import math

import numpy as np
import pytest
import xarray as xr

from granpipe import physics
from granpipe.cli import main
from granpipe.datasets import CorruptDatasetError, open_dataset, write_netcdf
from granpipe.variables import make_dataset
from granpipe.scene import Scene, SceneError
from granpipe.simulate import simulate


def test_scene_round_trips_through_dict_and_json():
    scene = Scene.from_dict({"grains": {"N": 3}, "drive": {"Gamma": 15.7},
                             "observables": {"trajectory_windows": [[1, 2]]}, "integration": {"periods": 2}})
    assert Scene.from_dict(scene.to_dict()) == scene
    assert Scene.from_dict(json.loads(scene.to_json())) == scene


def test_scene_is_frozen():
    with pytest.raises(AttributeError):
        Scene().grains.N = 3


def test_either_or_pairs():
    by_length = Scene.from_dict({"tube": {"length_m": 0.05}})
    assert physics.derive(by_length).phi == pytest.approx(0.5)
    by_amplitude = Scene.from_dict({"drive": {"amplitude_m": 1e-3}})
    assert physics.derive(by_amplitude).Gamma == pytest.approx(1e-3 * (2 * math.pi * 50) ** 2 / 9.81)
    with pytest.raises(SceneError, match="exactly one of phi and length_m"):
        Scene.from_dict({"tube": {"phi": 0.5, "length_m": 0.05}})


def test_derived_values_by_hand():
    d = physics.derive(Scene())
    m = 7800 * math.pi * 0.005**3 / 6
    y = 1e10 / (1 - 0.09)
    assert d.mass_kg == pytest.approx(m, rel=1e-12)
    assert d.k_wall == pytest.approx(4 / 3 * y / 2 * math.sqrt(0.0025), rel=1e-12)
    assert d.k_grain == pytest.approx(4 / 3 * y / 2 * math.sqrt(0.00125), rel=1e-12)
    assert d.amplitude_m == pytest.approx(20 * 9.81 / (2 * math.pi * 50) ** 2, rel=1e-12)
    assert d.length_m == pytest.approx(0.05)
    assert d.dynamical_clearance_m == pytest.approx(0.025 + 2 * d.amplitude_m)
    assert physics.HERTZ_DURATION_COEFF == pytest.approx(2.9432, abs=1e-4)
    # 2.23 of the paper is 2.9432 * 2^(-2/5) (reduced mass m/2)
    assert physics.HERTZ_DURATION_COEFF * 2**-0.4 == pytest.approx(2.23, abs=5e-3)


def test_master_equation_matches_both_forms():
    d = physics.derive(Scene())
    e1 = physics.master_equation_energy_J(1, d.mass_kg, 5, 0.005, 0.5, d.amplitude_m, 50.0)
    closed = 2 * 25 * d.mass_kg * 0.005**2 * 50**2 * ((1 / 0.5 - 1) + 2 * d.amplitude_m / (5 * 0.005)) ** 2
    assert e1 == pytest.approx(closed, rel=1e-12)


def test_write_is_atomic_and_read_detects_damage(tmp_path):
    ds = make_dataset({"kinetic_energy": np.arange(3.0)}, {"period": np.arange(3)}, {"scene": "{}"})
    path = write_netcdf(ds, tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == [path]
    back = open_dataset(path)
    assert back.kinetic_energy.attrs["units"] == "J"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CorruptDatasetError, match="run.nc"):
        open_dataset(path)


def test_registry_rejects_unknown_and_misshaped_variables():
    with pytest.raises(KeyError, match="registry"):
        make_dataset({"energy_J_typo": np.zeros(2)}, {}, {})
    with pytest.raises(ValueError, match="dims"):
        make_dataset({"wall_work": np.zeros(3)}, {}, {})


def test_every_variable_of_a_run_has_cf_attributes():
    ds = simulate(Scene.from_dict({"integration": {"periods": 1},
                                   "observables": {"trajectory_windows": [[0, 1]]}}))
    for name in list(ds.data_vars) + list(ds.coords):
        assert ds[name].attrs.get("units") is not None, name
        assert ds[name].attrs.get("long_name"), name
    assert Scene.from_dict(json.loads(ds.attrs["scene"])).grains.N == 5
    assert ds.attrs["granpipe_version"]


def test_cli_simulate_writes_netcdf(tmp_path, capsys):
    out = tmp_path / "run.nc"
    assert main(["simulate", "--n", "2", "--gamma", "5", "--periods", "1", "-o", str(out)]) == 0
    ds = xr.open_dataset(out)
    assert ds.attrs["N"] == 2 and ds.attrs["Gamma"] == 5.0
    ds.close()


def test_cli_collide_json(capsys):
    assert main(["collide", "--partner", "grain", "--speed", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["velocity_restitution"]["closed_form"] == pytest.approx(math.sqrt(0.9))
    assert out["velocity_restitution"]["relative_error"] < 1e-7


def test_cli_rejects_bad_input_before_running(tmp_path, capsys):
    out = tmp_path / "run.nc"
    assert main(["simulate", "--phi", "1.2", "-o", str(out)]) == 2
    assert "tube.phi = 1.2" in capsys.readouterr().err
    assert not out.exists()
