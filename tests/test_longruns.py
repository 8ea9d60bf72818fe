"""``granpipe occupation`` (granpipe.longruns): long runs of many starts, read as states.

The statistics themselves are tested in tests/test_occupation.py; here: the
command refuses bad input by name before any run, and its numbers are those of
the analysis applied to the same replicas simulated one by one; likewise
``granpipe hysteresis``, whose branches are those of steps continued by hand.
"""

import math

import json

import numpy as np
import pytest

from granpipe import cli
from granpipe.analysis.occupation import detect_states, occupation_dataset
from granpipe.analysis.sweep import point_of
from granpipe.datasets import open_dataset
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.starts import replica_scene

TINY = ["--n", "3", "--gamma", "12", "20", "--replicas", "2", "--periods", "500",
        "--snapshot-periods", "250", "450"]


@pytest.mark.parametrize("option, value, named", [
    ("--gamma", "-3", "drive.Gamma = -3"),
    ("--gamma", "abc", "drive.Gamma = 'abc'"),
    ("--replicas", "0", "replicas = 0"),
    ("--replicas", "2.5", "replicas = 2.5"),
    ("--seed", "-1", "seed = -1"),
    ("--phi", "1.5", "tube.phi = 1.5"),
    ("--periods", "100", "integration.periods = 100: must be at least 225"),
    ("--snapshot-periods", "0", "snapshot_periods = 0"),
    ("--snapshot-periods", "401", "snapshot_periods = 401: must be an integer in [1, 400]"),
])
def test_bad_input_is_refused_by_name_before_any_run(option, value, named, capsys, monkeypatch):
    monkeypatch.setattr("granpipe.simulate.simulate", lambda *a, **k: pytest.fail("a run was started"))
    options = {"--n": "3", "--gamma": "12", "--replicas": "2", "--periods": "400", option: value}
    assert cli.main(["occupation", *(word for pair in options.items() for word in pair)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err


def test_the_numbers_are_the_analysis_of_the_same_replicas(tmp_path, capsys):
    out = tmp_path / "occ.nc"
    assert cli.main(["occupation", *TINY, "--json", "--snapshots", "-o", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    rows = printed["points"]
    assert [row["Gamma"] for row in rows] == [12.0, 20.0]
    written = open_dataset(out)
    base = Scene.from_dict({"grains": {"N": 3}, "integration": {"periods": 500, "transient_periods": 0},
                            "observables": {"episodes": False, "trajectory_windows": []}})
    states, levels_at = {}, {}
    for gamma in (12, 20):
        for r in range(2):
            run = simulate(replica_scene(base.replace(drive={"Gamma": gamma}), 20261216, r), progress=False)
            states.setdefault(point_of(run), []).append(detect_states(run))
            levels_at.setdefault(gamma, []).append([detect_states(run).level_at(p) for p in (250, 450)])
    expected = occupation_dataset(states, snapshot_periods=(250, 450))
    for name in ("occupation", "occupation_low", "occupation_high", "time_in_level", "level_exits",
                 "switch_rate", "mean_level"):
        np.testing.assert_array_equal(written[name].values, expected[name].values, err_msg=name)
    # every point's time is shared out among the levels and the unresolved blocks
    total = written["occupation"].sum("level") + written["unresolved_time_fraction"]
    np.testing.assert_allclose(total.values, 1.0)
    for row in rows:
        assert row["runs"] == 2
        assert abs(sum(lv["occupation"] for lv in row["levels"]) - 1.0) < 0.05
    _check_snapshots(printed["snapshots"], levels_at, written)


def _check_snapshots(snapshots, levels_at, written):
    """Each snapshot's fractions count the runs resolved there, with their Wilson interval;
    the distance is half the summed gap to the occupation renormalised over the resolved time."""
    from granpipe.analysis.states import wilson_interval

    for row in snapshots:
        levels = np.array(levels_at[int(row["Gamma"])])             # (run, period)
        occupation = written["occupation"].sel(Gamma=row["Gamma"]).squeeze().values[:4]
        for i, snap in enumerate(row["snapshots"]):
            at = levels[:, i][levels[:, i] >= 0]
            assert snap["runs"] == at.size
            gap = 0.0
            for lv in range(4):
                share = float(np.mean(at == lv)) if at.size else math.nan
                if str(lv) in snap["levels"]:
                    cell = snap["levels"][str(lv)]
                    assert cell["fraction"] == pytest.approx(share)
                    assert (cell["low"], cell["high"]) == pytest.approx(wilson_interval(int((at == lv).sum()), at.size))
                gap += abs(share - occupation[lv] / occupation.sum())
            assert snap["distance"] == pytest.approx(gap / 2) or (at.size == 0 and math.isnan(snap["distance"]))
        assert sum(c["occupation"] for c in row["occupation"].values()) == pytest.approx(1.0)


HYSTERESIS = ["--n", "3", "--gamma", "8", "12", "16", "--dwell", "200", "300"]


@pytest.mark.parametrize("option, value, named", [
    ("--dwell", "150", "dwell = 150: must be an integer in [200,"),
    ("--dwell", "250.5", "dwell = 250.5"),
    ("--gamma", "16 12", "gamma = [16, 12]: give at least two Gammas, in ascending order"),
    ("--gamma", "12", "give at least two Gammas"),
    ("--gamma", "-3 8", "drive.Gamma = -3"),
    ("--sweeps", "0", "sweeps = 0"),
    ("--n", "0", "grains.N = 0"),
    # a step of 1e7 periods records 68 GB of impacts: refused, not a MemoryError's traceback
    ("--dwell", "10000000", "dwell = 10000000: a step of 10000000 periods (its integration.periods): "
                            "scene needs about 69599.3 MB"),
    ("--memory-limit-mb", "abc", "--memory-limit-mb = 'abc'"),
])
def test_hysteresis_refuses_bad_input_by_name_before_any_run(option, value, named, capsys, monkeypatch):
    monkeypatch.setattr("granpipe.simulate.simulate", lambda *a, **k: pytest.fail("a run was started"))
    monkeypatch.setenv("GRANPIPE_MEMORY_LIMIT_MB", "10000")   # whatever this machine has
    words = {"--n": ["3"], "--gamma": ["8", "12", "16"], "--dwell": ["200"], option: value.split()}
    assert cli.main(["hysteresis", *(w for key, values in words.items() for w in (key, *values))]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err


def test_hysteresis_branches_are_steps_continued_by_hand(tmp_path, capsys):
    from granpipe.analysis import summarize_run
    from granpipe.analysis.occupation import loop_widths
    from granpipe.analysis.states import run_outcome

    out = tmp_path / "loops.nc"
    assert cli.main(["hysteresis", *HYSTERESIS, "--sweeps", "2", "--json", "-o", str(out)]) == 0
    rows = json.loads(capsys.readouterr().out)
    written = open_dataset(out)
    base = Scene.from_dict({"grains": {"N": 3}, "observables": {"episodes": False, "trajectory_windows": []}})
    for row in rows:
        dwell, k = row["dwell_periods"], row["sweep_start"]
        branches = {}
        for direction, gammas in (("up", [8, 12, 16]), ("down", [16, 12, 8])):
            parent, n = None, []
            for gamma in gammas:
                step = base.replace(drive={"Gamma": gamma},
                                    integration={"periods": dwell, "transient_periods": 100})
                if parent is None:
                    step = replica_scene(step, 20261216, k)
                run = simulate(step, progress=False, continue_from=parent)
                outcome = run_outcome(summarize_run(run, window=(100, dwell), energy_window=(dwell - 100, dwell)))
                n.append(float(outcome.n_resonant) if outcome.resolved else math.nan)
                parent = run
            branches[direction] = n if direction == "up" else n[::-1]
        np.testing.assert_array_equal(row["up"], branches["up"])
        np.testing.assert_array_equal(row["down"], branches["down"])
        widths, area = loop_widths(np.array([8.0, 12.0, 16.0]), np.array(branches["up"]),
                                   np.array(branches["down"]), 3)
        at = written.sel(continuation_dwell=dwell, sweep_start=k).squeeze(("phi", "N", "f"))
        np.testing.assert_array_equal(at["loop_width"].values, widths)
        assert row["loop_area"] == pytest.approx(area, nan_ok=True)
    assert sorted({(r["dwell_periods"], r["sweep_start"]) for r in rows}) == [(200, 0), (200, 1), (300, 0), (300, 1)]
