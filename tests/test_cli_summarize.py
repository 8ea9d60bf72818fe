"""`granpipe summarize` (issue 15): the states of granpipe.analysis.summarize_run,
as a table and as JSON, with the documented default windows; runs it cannot
summarise and bad windows are refused with status 2 and a named error.

Two short runs (N = 5, phi = 0.5, f = 50 Hz, 30 periods): Gamma = 35, one
locked complete-resonance state whose energy the master equation predicts
(E_t = n E_1 with n = 5); Gamma = 25, whose states switch.
"""

from __future__ import annotations

import json

import pytest

from granpipe.analysis import summarize_run
from granpipe.cli import main
from granpipe.datasets import open_dataset, write_netcdf
from granpipe.scene import Scene
from granpipe.simulate import simulate

PERIODS = 30


def _run_file(tmp_path_factory, name: str, **sections) -> str:
    scene = Scene.from_dict({"integration": {"periods": PERIODS}, **sections})
    return str(write_netcdf(simulate(scene), tmp_path_factory.mktemp("runs") / name))


@pytest.fixture(scope="module")
def locked(tmp_path_factory):
    return _run_file(tmp_path_factory, "locked.nc", drive={"Gamma": 35})


@pytest.fixture(scope="module")
def switching(tmp_path_factory):
    return _run_file(tmp_path_factory, "switching.nc", drive={"Gamma": 25})


def _summarize(capsys, *args: str) -> tuple[int, str, str]:
    status = main(["summarize", *args])
    out, err = capsys.readouterr()
    return status, out, err


def _expected_states(path: str, window=(15, 30), energy_window=(27, 30)):
    s = summarize_run(open_dataset(path), window=window, energy_window=energy_window)
    return s, [(int(a), int(b), int(n), str(m)) for a, b, n, m in
               zip(s["state_start"].values, s["state_end"].values, s["state_n_resonant"].values,
                   s["state_mode"].values)]


def test_locked_run_prints_its_one_state(locked, capsys):
    status, out, err = _summarize(capsys, locked)
    assert status == 0 and err == ""
    rows = [line.split() for line in out.splitlines() if line.lstrip().startswith("[")]
    # how many periods the touching start takes to lock is a chaotic transient's
    # length, which round-off in the kernel changes (0 or 9 periods here): a
    # transient row may come first, and the locked state holds to the end
    if len(rows) == 2:
        assert rows[0][2:4] == ["-", "transient"] and rows[1][0] == "[" + rows[0][1].rstrip(")") + ","
        rows = rows[1:]
    assert len(rows) == 1
    start, end, n, mode, e_ratio = rows[0][:5]
    assert (end, n, mode) == ("30)", "5", "CRM") and int(start.strip("[,")) <= 10
    assert float(e_ratio) == pytest.approx(5.0, rel=0.05)  # master equation: E_t = n E_1
    assert "switches: none" in out
    assert "window [15, 30)" in out and "energy window [27, 30)" in out  # second half, last tenth


def test_json_parses_and_holds_the_summary_states(switching, capsys):
    status, out, _ = _summarize(capsys, switching, "--json")
    assert status == 0
    report = json.loads(out)
    summary, expected = _expected_states(switching)
    got = [(s["start_period"], s["end_period"], s["n_resonant"], s["mode"]) for s in report["states"]]
    assert got == expected
    assert len(expected) > 1, "the Gamma = 25 run should change state"
    assert report["window"] == [15, 30] and report["energy_window"] == [27, 30]
    assert len(report["switches"]) == int(summary["n_switches"])
    steady = [s for s in report["states"] if not s["transient"]]
    assert [sw["period"] for sw in report["switches"]] == [s["start_period"] for s in steady[1:]]
    for state, e_t in zip(report["states"], summary["state_E_t"].values):
        assert state["E_t_over_E1"] == pytest.approx(e_t / float(summary["master_energy_n1"]))


def test_table_lists_every_state_and_switch(switching, capsys):
    status, out, _ = _summarize(capsys, switching)
    assert status == 0
    summary, expected = _expected_states(switching)
    rows = [line.split() for line in out.splitlines() if line.lstrip().startswith("[")]
    assert [(r[0], r[1], r[3]) for r in rows] == [(f"[{a},", f"{b})", m) for a, b, _, m in expected]
    switch_lines = [line for line in out.splitlines() if line.startswith("  period ")]
    assert len(switch_lines) == int(summary["n_switches"])


def test_windows_are_options(locked, capsys):
    status, out, _ = _summarize(capsys, locked, "--json", "--window", "10:30", "--energy-window", "20:30")
    assert status == 0
    report = json.loads(out)
    summary, _ = _expected_states(locked, (10, 30), (20, 30))
    assert report["window"] == [10, 30] and report["energy_window"] == [20, 30]
    assert report["window_result"]["E_t_J"] == pytest.approx(float(summary["E_t"]))


@pytest.mark.parametrize("args, named", [
    (["--window", "0:40"], "--window = (0, 40)"),
    (["--window", "20:10"], "--window = (20, 10)"),
    (["--window", "twenty"], "--window = 'twenty'"),
    (["--energy-window", "1.5:30"], "--energy-window = (1.5, 30)"),
])
def test_bad_windows_are_refused_by_name(locked, capsys, args, named):
    status, out, err = _summarize(capsys, locked, *args)
    assert status == 2 and out == ""
    assert named in err and "Traceback" not in err


def test_a_run_without_impacts_is_refused(tmp_path_factory, capsys):
    path = _run_file(tmp_path_factory, "no_impacts.nc", observables={"impacts": False})
    status, _, err = _summarize(capsys, path)
    assert status == 2
    assert "observables.impacts" in err


def test_a_damaged_file_is_refused(tmp_path, capsys):
    path = tmp_path / "run.nc"
    path.write_bytes(b"not a netCDF file")
    status, _, err = _summarize(capsys, str(path))
    assert status == 2 and "not a readable netCDF file" in err


@pytest.fixture(scope="module")
def study(tmp_path_factory, locked, switching):
    """A study's batch file holding both runs, as replicas 0 and 1 (granpipe.batchfile)."""
    from granpipe import batchfile

    runs = {"G35_r0": open_dataset(locked), "G25_r1": open_dataset(switching)}
    index = {"G35_r0": {"Gamma": 35.0, "replica": 0}, "G25_r1": {"Gamma": 25.0, "replica": 1}}
    return str(write_netcdf(batchfile.pack(runs, index, "test"), tmp_path_factory.mktemp("study") / "b002.nc"))


@pytest.mark.parametrize("selection", [["--gamma", "25", "--replica", "1"], ["--gamma", "25"],
                                       ["--run", "G25_r1"], []])
def test_a_run_of_a_study_file_is_summarised_as_its_own_file(study, switching, capsys, selection):
    target = [study, *selection] if selection else [f"{study}::G25_r1"]
    status, out, err = _summarize(capsys, *target, "--json")
    assert status == 0, err
    status, alone, _ = _summarize(capsys, switching, "--json")
    assert status == 0
    strip = lambda text: {k: v for k, v in json.loads(text).items() if k != "file"}
    assert strip(out) == strip(alone)


@pytest.mark.parametrize("selection, message", [
    ([], "2 runs of the batch match"), (["--gamma", "30"], "0 runs of the batch match Gamma = 30"),
    (["--run", "G30_r0"], "no run 'G30_r0'")])
def test_a_study_file_without_one_run_selected_is_refused_naming_the_choices(study, capsys, selection, message):
    status, out, err = _summarize(capsys, study, *selection)
    assert status == 2 and message in err and "G35_r0" in err and "Traceback" not in err, err


def test_a_selection_on_a_single_run_file_is_refused(locked, capsys):
    status, _, err = _summarize(capsys, locked, "--replica", "1")
    assert status == 2 and "holds one run" in err, err


def test_a_replica_of_a_study_file_is_simulated_again_with_a_trajectory(tmp_path, capsys):
    """`granpipe simulate --scene-of FILE::NAME --trajectory`: the replica's own
    scene and start, so the same run (Verlet: a trajectory leaves its steps as they are)."""
    from granpipe.batch import replica_batch

    scene = {"grains": {"N": 2}, "drive": {"Gamma": 20.0},
             "integration": {"integrator": "verlet", "dt_s": 2.0e-7, "periods": 4, "transient_periods": 2},
             "observables": {"energy": True, "impacts": True}}
    runs = {f"G20_r{r}": {"scene": scene, "replica": r} for r in range(2)}
    replica_batch(runs, tmp_path / "runs.nc", tmp_path / "summaries.nc", {"seed": 7, "velocity_scale": 1.0},
                  {"window": (2, 4), "energy_window": (3, 4)}, {"simulation": "s", "analysis": "a"},
                  tmp_path / "checkpoints")
    capsys.readouterr()
    assert main(["simulate", "--scene-of", f"{tmp_path / 'runs.nc'}::G20_r1", "--trajectory", "3:4",
                 "-o", str(tmp_path / "again.nc")]) == 0
    again, original = open_dataset(tmp_path / "again.nc"), open_dataset(f"{tmp_path / 'runs.nc'}::G20_r1")
    assert again.attrs["replica"] == 1 and again.sizes["time"] > 0
    for name in ("energy_start", "final_x", "final_v"):
        assert (again[name].values == original[name].values).all(), name
    assert main(["simulate", "--scene-of", str(tmp_path / "runs.nc"), "-o", str(tmp_path / "x.nc")]) == 2
    assert "name one as FILE::NAME" in capsys.readouterr().err


@pytest.mark.parametrize("selection, message", [
    (["--gamma", "abc"], "--gamma 'abc': must be a number"),
    (["--replica", "nan"], "--replica nan: must be a number"),
])
def test_a_selection_that_is_not_a_number_is_refused_by_name(study, capsys, selection, message):
    status, _, err = _summarize(capsys, study, *selection)
    assert status == 2 and message in err and "Traceback" not in err, err


def test_a_missing_file_is_refused_as_missing(tmp_path, capsys):
    for command in (["summarize"], ["animate", "-o", str(tmp_path / "a.gif")]):
        status = main([*command[:1], str(tmp_path / "missing.nc"), *command[1:]])
        err = capsys.readouterr().err
        assert status == 2 and "missing.nc': no such file" in err and "no output written" not in err, err


def test_scene_of_a_file_without_a_scene_is_refused(tmp_path, capsys):
    """An occupation or other granpipe file that holds no run's scene."""
    import xarray as xr

    other = write_netcdf(xr.Dataset({"x": ("a", [1.0])}, attrs={"granpipe_version": "0"}), tmp_path / "o.nc")
    status = main(["simulate", "--scene-of", str(other), "-o", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err
    assert status == 2 and "holds no scene" in err, err
