"""``granpipe occupation`` (granpipe.longruns): long runs of many starts, read as states.

The statistics themselves are tested in tests/test_occupation.py; here: the
command refuses bad input by name before any run, and its numbers are those of
the analysis applied to the same replicas simulated one by one.
"""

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

TINY = ["--n", "3", "--gamma", "12", "20", "--replicas", "2", "--periods", "400"]


@pytest.mark.parametrize("option, value, named", [
    ("--gamma", "-3", "drive.Gamma = -3"),
    ("--gamma", "abc", "drive.Gamma = 'abc'"),
    ("--replicas", "0", "replicas = 0"),
    ("--replicas", "2.5", "replicas = 2.5"),
    ("--seed", "-1", "seed = -1"),
    ("--phi", "1.5", "tube.phi = 1.5"),
    ("--periods", "100", "integration.periods = 100: must be at least 225"),
])
def test_bad_input_is_refused_by_name_before_any_run(option, value, named, capsys, monkeypatch):
    monkeypatch.setattr("granpipe.simulate.simulate", lambda *a, **k: pytest.fail("a run was started"))
    options = {"--n": "3", "--gamma": "12", "--replicas": "2", "--periods": "400", option: value}
    assert cli.main(["occupation", *(word for pair in options.items() for word in pair)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err


def test_the_numbers_are_the_analysis_of_the_same_replicas(tmp_path, capsys):
    out = tmp_path / "occ.nc"
    assert cli.main(["occupation", *TINY, "--json", "-o", str(out)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [row["Gamma"] for row in rows] == [12.0, 20.0]
    written = open_dataset(out)
    base = Scene.from_dict({"grains": {"N": 3}, "integration": {"periods": 400, "transient_periods": 0},
                            "observables": {"episodes": False, "trajectory_windows": []}})
    states = {}
    for gamma in (12, 20):
        for r in range(2):
            run = simulate(replica_scene(base.replace(drive={"Gamma": gamma}), 20261216, r), progress=False)
            states.setdefault(point_of(run), []).append(detect_states(run))
    expected = occupation_dataset(states)
    for name in ("occupation", "occupation_low", "occupation_high", "time_in_level", "level_exits",
                 "switch_rate", "mean_level"):
        np.testing.assert_array_equal(written[name].values, expected[name].values, err_msg=name)
    # every point's time is shared out among the levels and the unresolved blocks
    total = written["occupation"].sum("level") + written["unresolved_time_fraction"]
    np.testing.assert_allclose(total.values, 1.0)
    for row in rows:
        assert row["runs"] == 2
        assert abs(sum(lv["occupation"] for lv in row["levels"]) - 1.0) < 0.05
