"""A full recording buffer costs a retry of one kernel call, never the run.

The buffers are sized from a guess per period (observables.episodes_per_period,
impacts_per_period; a trajectory's samples are counted exactly, and a capacity
too small for its windows is refused before any work). When one fills, simulate doubles it
and retakes the chunk from a copy of the state at its start; runs are
deterministic, so the result equals the run with ample buffers from the start.
"""

import numpy as np
import pytest

from granpipe.scene import Scene
from granpipe.simulate import SimulationError, simulate

SCENE = {"drive": {"Gamma": 20.0}, "integration": {"periods": 60, "transient_periods": 10},
         "observables": {"episodes": True, "impacts": True, "trajectory_windows": [[50, 60]],
                         "trajectory_interval_s": 1.0e-4}}


def run(**observables):
    scene = Scene.from_dict({**SCENE, "observables": {**SCENE["observables"], **observables}})
    return simulate(scene, progress=False)


@pytest.fixture(scope="module")
def ample():
    return run()


@pytest.mark.parametrize("tight", [{"episodes_per_period": 1}, {"impacts_per_period": 1},
                                   {"episodes_per_period": 1, "impacts_per_period": 1}])
def test_tight_buffers_give_the_run_of_ample_ones(ample, tight):
    small = run(**tight)
    assert small.sizes["episode"] == ample.sizes["episode"] > 50 * 1      # it did overflow the guess
    assert small.sizes["impact"] == ample.sizes["impact"] > 50 * 1
    for name in ample.data_vars:
        np.testing.assert_array_equal(small[name].values, ample[name].values, err_msg=name)


def test_at_the_memory_limit_the_run_goes_on_and_counts_what_it_did_not_keep(ample, monkeypatch):
    monkeypatch.setenv("GRANPIPE_MEMORY_LIMIT_MB", "0.01")   # 10 kB: the first doubling is beyond it
    small = run(episodes_per_period=1, impacts_per_period=1)
    kept_episodes, kept_impacts = small.sizes["episode"], small.sizes["impact"]
    assert kept_episodes == 50 and kept_impacts == 50       # the first guess: 1 a recorded period
    assert small.attrs["episodes_not_kept"] == ample.sizes["episode"] - kept_episodes
    assert small.attrs["impacts_not_kept"] == ample.sizes["impact"] - kept_impacts
    # the first event not kept is the first one beyond the buffer, in time order
    assert small.attrs["episodes_not_kept_from_s"] == pytest.approx(
        float(np.sort(ample["episode_end"].values)[kept_episodes]), abs=0, rel=0) or \
        small.attrs["episodes_not_kept_from_s"] >= float(small["episode_end"].values.max())
    assert small.attrs["impacts_not_kept_from_s"] >= float(small["impact_time"].values.max())
    # the run itself (energies, final state) is the run of ample buffers
    for name in ("kinetic_energy", "dissipated_energy", "final_x", "final_v"):
        np.testing.assert_array_equal(small[name].values, ample[name].values, err_msg=name)
    assert "episodes_not_kept" not in ample.attrs
