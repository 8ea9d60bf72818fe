"""The memory estimate (granpipe.resources) against what a run really allocates.

The kernel part must equal, byte for byte, the arrays of
``granpipe.simulate.allocate``; the Dataset part, given the counts a run
recorded, must equal the Dataset's ``nbytes``: so that neither can drift from
the code it estimates. Then the limit: where it comes from, and the refusal.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from granpipe import resources
from granpipe import physics
from granpipe.kernels import layout as L
from granpipe.resources import (ResourceError, available_bytes, cgroup_headroom_bytes, check_memory,
                                dataset_parts, estimate_memory, kernel_parts, memory_limit_bytes)
from granpipe.scene import Scene
from granpipe.simulate import allocate, simulate


def _arrays(obj):
    """Every numpy array reachable from obj (dataclasses, named tuples, tuples, dicts)."""
    if isinstance(obj, np.ndarray):
        yield obj
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from _arrays(getattr(obj, f.name))
    elif isinstance(obj, (tuple, list)):
        for item in obj:
            yield from _arrays(item)
    elif isinstance(obj, dict):
        for item in obj.values():
            yield from _arrays(item)


SCENES = {
    "default": {},
    "one grain, nothing recorded": {"grains": {"N": 1}, "observables": {"energy": False, "impacts": False,
                                                                        "episodes": False}},
    "transient and trajectories": {"grains": {"N": 7}, "integration": {"periods": 30, "transient_periods": 10},
                                   "observables": {"trajectory_windows": [[1, 3], [20, 30]],
                                                   "trajectory_interval_s": 1.0e-5}},
    "fifty grains, small buffers": {"grains": {"N": 50}, "tube": {"phi": 0.9},
                                    "observables": {"episodes_per_period": 3, "impacts_per_period": 2}},
}


@pytest.mark.parametrize("case", list(SCENES))
def test_kernel_estimate_is_what_allocate_allocates(case):
    scene = Scene.from_dict(SCENES[case])
    allocated = sum(a.nbytes for a in _arrays(allocate(scene, physics.derive(scene))))
    assert sum(kernel_parts(scene).values()) == allocated


def test_kernel_estimate_follows_the_buffers():
    """Doubling what sizes a buffer doubles its estimate (the estimate reads the scene)."""
    base = Scene().replace(integration={"periods": 100})
    more = base.replace(observables={"episodes_per_period": 800})
    assert kernel_parts(more)["episodes"] == 2 * kernel_parts(base)["episodes"] == 2 * 100 * 400 * L.NEP * 8


RUNS = {
    "everything": {"grains": {"N": 3}, "integration": {"periods": 4, "transient_periods": 1},
                   "observables": {"trajectory_windows": [[2, 4]], "trajectory_interval_s": 1.0e-4}},
    "energy only": {"integration": {"periods": 3},
                    "observables": {"impacts": False, "episodes": False}},
    "impacts, no energy": {"grains": {"N": 2}, "integration": {"periods": 3},
                           "observables": {"energy": False, "episodes": False}},
}


@pytest.mark.parametrize("case", list(RUNS))
def test_dataset_estimate_is_the_datasets_size(case):
    scene = Scene.from_dict(RUNS[case])
    ds = simulate(scene, progress=False)
    counts = {"episodes": ds.sizes.get("episode", 0), "impacts": ds.sizes.get("impact", 0),
              "samples": ds.sizes.get("time", 0)}
    assert sum(dataset_parts(scene, **counts).values()) == ds.nbytes
    # with the buffers full (the estimate check_memory uses), an upper bound
    assert sum(dataset_parts(scene).values()) >= ds.nbytes
    if scene.observables.episodes:
        assert counts["episodes"] > 0, "the run recorded no episode: the test checks nothing"


def test_check_memory_refuses_naming_the_parameters():
    scene = Scene().replace(integration={"periods": 100_000})
    with pytest.raises(ResourceError) as err:
        check_memory(scene, limit_bytes=100 * resources.MB)
    message = str(err.value)
    assert "more than the limit of 100 MB" in message
    assert "episodes" in message and "observables.episodes_per_period = 400" in message
    assert "100000 recorded periods" in message
    assert check_memory(scene, limit_bytes=10**13).total_bytes == estimate_memory(scene).total_bytes


def test_limit_from_the_environment(monkeypatch):
    monkeypatch.setenv("GRANPIPE_MEMORY_LIMIT_MB", "250.5")
    assert memory_limit_bytes() == (250_500_000, "GRANPIPE_MEMORY_LIMIT_MB")
    with pytest.raises(ResourceError, match="more than the limit of 250.5 MB"):
        check_memory(Scene().replace(integration={"periods": 100_000}))
    monkeypatch.setenv("GRANPIPE_MEMORY_LIMIT_MB", "-3")
    with pytest.raises(ResourceError, match="GRANPIPE_MEMORY_LIMIT_MB = '-3': must be a number > 0"):
        memory_limit_bytes()


def test_default_limit_is_a_fraction_of_the_tighter_available(monkeypatch):
    monkeypatch.delenv("GRANPIPE_MEMORY_LIMIT_MB", raising=False)
    monkeypatch.setattr(resources, "available_bytes", lambda: 8_000 * resources.MB)
    monkeypatch.setattr(resources, "cgroup_headroom_bytes", lambda: None)
    assert memory_limit_bytes()[0] == int(resources.AVAILABLE_FRACTION * 8_000 * resources.MB)
    monkeypatch.setattr(resources, "cgroup_headroom_bytes", lambda: 1_000 * resources.MB)
    limit, source = memory_limit_bytes()
    assert limit == int(resources.AVAILABLE_FRACTION * 1_000 * resources.MB) and "1000 MB available" in source
    monkeypatch.setattr(resources, "available_bytes", lambda: None)
    monkeypatch.setattr(resources, "cgroup_headroom_bytes", lambda: None)
    assert memory_limit_bytes()[0] is None
    check_memory(Scene())   # an unknown limit refuses nothing


def test_available_bytes_reads_meminfo(tmp_path):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:       24683536 kB\nMemFree:  100 kB\nMemAvailable:   23633656 kB\n")
    assert available_bytes(meminfo) == 23633656 * 1024
    assert available_bytes(tmp_path / "missing") > 0   # falls back to the physical memory


def test_cgroup_headroom_v2_and_v1(tmp_path):
    own = tmp_path / "cgroup"
    root = tmp_path / "fs"
    (root / "job").mkdir(parents=True)
    (root / "job" / "memory.max").write_text("1000000\n")
    (root / "job" / "memory.current").write_text("400000\n")
    own.write_text("0::/job\n")
    assert cgroup_headroom_bytes(root, own) == 600_000
    (root / "job" / "memory.max").write_text("max\n")
    assert cgroup_headroom_bytes(root, own) is None
    v1 = root / "memory" / "slurm" / "job_7"
    v1.mkdir(parents=True)
    (v1 / "memory.limit_in_bytes").write_text("5000000\n")
    (v1 / "memory.usage_in_bytes").write_text("1000000\n")
    (root / "memory" / "memory.limit_in_bytes").write_text("9223372036854771712\n")   # v1's "no limit"
    (root / "memory" / "memory.usage_in_bytes").write_text("7\n")
    own.write_text("4:memory:/slurm/job_7\n0::/\n")
    assert cgroup_headroom_bytes(root, own) == 4_000_000
    assert cgroup_headroom_bytes(tmp_path / "none", tmp_path / "no-cgroup") is None


@pytest.fixture(scope="module")
def long_parent():
    """A parent of 3000 periods (energy only: cheap) and a 5-period continuation of it."""
    parent_scene = Scene.from_dict({"grains": {"N": 2}, "integration": {"periods": 3000},
                                    "observables": {"impacts": False, "episodes": False}})
    return simulate(parent_scene, progress=False), parent_scene.replace(integration={"periods": 5})


def test_continued_run_estimate_counts_the_parents_rows_and_start_state(long_parent):
    """A continued run's per-period arrays span the parent's 3000 rows too, it keeps
    the state it started from, and its Dataset stores that state as start_*: the
    estimate counts all of it (it used to count the run's own 5 periods only)."""
    from granpipe import restart

    parent, scene = long_parent
    origin = restart.origin(parent, scene)
    allocated = sum(a.nbytes for a in _arrays(allocate(scene, physics.derive(scene), origin)))
    assert sum(kernel_parts(scene, origin.period).values()) == allocated
    assert allocated > 3000 * L.NPA * 8   # the parent's rows are there
    ds = simulate(scene, progress=False, continue_from=parent)
    assert "start_x" in ds and sum(dataset_parts(scene, first_period=origin.period).values()) == ds.nbytes
    estimate = estimate_memory(scene, origin.period)
    assert estimate.total_bytes >= allocated + ds.nbytes
    assert estimate.total_bytes > estimate_memory(scene).total_bytes + 3000 * L.NPA * 8


def test_cli_refuses_a_continuation_whose_parent_rows_pass_the_limit(long_parent, tmp_path, capsys):
    """100 kB: enough for 5 periods alone, not for the 3000 rows of the parent they follow."""
    from granpipe import cli
    from granpipe.datasets import write_netcdf

    parent, scene = long_parent
    assert estimate_memory(scene).total_bytes < 100_000 < estimate_memory(scene, 3000).total_bytes
    write_netcdf(parent, tmp_path / "parent.nc")
    out = tmp_path / "next.nc"
    code = cli.main(["simulate", "--continue-from", str(tmp_path / "parent.nc"), "--periods", "5",
                     "--memory-limit-mb", "0.1", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "more than the limit of 0.1 MB" in err, err
    assert "after the 3000 periods of the run continued from" in err, err
    assert not out.exists()
