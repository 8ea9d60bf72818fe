"""Runs made once per recipe: a batch job reuses, by key, what its batch's previous
files and its checkpoints hold (granpipe.batch), and counts what it simulates."""

import numpy as np
import pytest

from granpipe import batch, batchfile, store
from granpipe.datasets import open_dataset

SCENE = {"grains": {"N": 2}, "tube": {"phi": 0.5}, "drive": {"Gamma": 20.0, "frequency_Hz": 50.0},
         "integration": {"integrator": "verlet", "dt_s": 2.0e-7, "periods": 4, "transient_periods": 2},
         "observables": {"energy": True, "impacts": True}}
ANALYSIS = {"window": (2, 4), "energy_window": (3, 4)}
REPLICAS = {"seed": 7, "velocity_scale": 1.0}
SOURCES = {"simulation": "sim", "analysis": "ana"}


def runs(gammas=(20.0,), replicas=2):
    out = {}
    for gamma in gammas:
        scene = {**SCENE, "drive": {**SCENE["drive"], "Gamma": gamma}}
        out.update({f"G{gamma:g}_r{r}": {"scene": scene, "replica": r} for r in range(replicas)})
    return out


def job(tmp_path, spec, sources=SOURCES):
    return batch.replica_batch(spec, tmp_path / "runs.nc", tmp_path / "summaries.nc", REPLICAS, ANALYSIS,
                               sources, tmp_path / "checkpoints")


def test_keys_ignore_key_order_and_see_every_value():
    a = store.recipe_key({"scene": {"N": 5, "phi": 0.5}, "code": "abc"})
    assert a == store.recipe_key({"code": "abc", "scene": {"phi": 0.5, "N": 5}})
    assert a != store.recipe_key({"scene": {"N": 5, "phi": 0.5000001}, "code": "abc"})
    assert a != store.recipe_key({"scene": {"N": 5, "phi": 0.5}, "code": "abd"})
    assert len(a) == 64


def test_a_rerun_simulates_only_new_points_and_new_replicas(tmp_path):
    assert job(tmp_path, runs()).simulated == 2
    again = job(tmp_path, runs())
    assert (again.simulated, again.reused) == (0, 2)
    more = job(tmp_path, runs(replicas=4))                   # K -> 2K: only the new replicas
    assert (more.simulated, more.reused) == (2, 2)
    wider = job(tmp_path, runs(gammas=(20.0, 21.0), replicas=4))  # one more Gamma: only its runs
    assert (wider.simulated, wider.reused) == (4, 4)
    names = batchfile.run_names(open_dataset(tmp_path / "runs.nc"))
    assert names == list(runs(gammas=(20.0, 21.0), replicas=4))
    assert not (tmp_path / "checkpoints").exists()           # removed once the files are written


def test_reused_runs_equal_simulated_ones_and_new_analysis_code_resummarises(tmp_path):
    fresh, reused = tmp_path / "fresh", tmp_path / "reused"
    fresh.mkdir(), reused.mkdir()
    job(fresh, runs(replicas=3))
    job(reused, runs(replicas=1))
    t = job(reused, runs(replicas=3), sources={**SOURCES, "analysis": "ana2"})
    assert (t.simulated, t.reused) == (2, 1) and t.analysis > 0
    a, b = open_dataset(fresh / "runs.nc"), open_dataset(reused / "runs.nc")
    for name in ("energy_start", "final_x", "final_v", "impact_count", "largest_impact_phase"):
        np.testing.assert_array_equal(a[name].values, b[name].values)   # bit for bit
    s = open_dataset(reused / "summaries.nc")
    assert len(set(s["summary_key"].values)) == 3
    # the reused run was summarised again from its file, which has no impact rows: the same summary
    fresh_summaries = open_dataset(fresh / "summaries.nc")
    for name in ("E_t", "n_resonant", "state_start", "mean_impact_phase", "impact_count_regularity"):
        np.testing.assert_array_equal(s[name].values, fresh_summaries[name].values)


def test_a_job_killed_half_way_keeps_its_finished_runs(tmp_path, monkeypatch):
    from granpipe import simulate as simulate_module

    real, calls = simulate_module.simulate_contents, []

    def dies_on_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt  # as a kill between two runs leaves it
        return real(*args, **kwargs)

    monkeypatch.setattr(simulate_module, "simulate_contents", dies_on_the_third)
    with pytest.raises(KeyboardInterrupt):
        job(tmp_path, runs(replicas=4))
    assert not (tmp_path / "runs.nc").exists() and len(list((tmp_path / "checkpoints").glob("*.ckpt"))) == 2
    monkeypatch.setattr(simulate_module, "simulate_contents", real)
    t = job(tmp_path, runs(replicas=4))
    assert (t.simulated, t.reused) == (2, 2)
    clean = tmp_path / "clean"
    clean.mkdir()
    job(clean, runs(replicas=4))
    np.testing.assert_array_equal(open_dataset(tmp_path / "runs.nc")["final_x"].values,
                                  open_dataset(clean / "runs.nc")["final_x"].values)


def test_a_damaged_previous_file_or_checkpoint_is_made_again(tmp_path):
    job(tmp_path, runs())
    data = (tmp_path / "runs.nc").read_bytes()
    (tmp_path / "runs.nc").write_bytes(data[: len(data) // 2])   # as a cut copy leaves it
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / ("0" * 64 + ".ckpt")).write_bytes(batchfile.CHECKPOINT_MAGIC + b" cut off")
    t = job(tmp_path, runs())
    assert t.simulated == 2
    open_dataset(tmp_path / "runs.nc")  # whole again


def runs_only_job(tmp_path, spec):
    return batch.replica_batch(spec, tmp_path / "runs.nc", None, REPLICAS, None, SOURCES, tmp_path / "checkpoints")


def test_a_batch_of_runs_alone_summarises_nothing_and_reuses_its_runs(tmp_path, monkeypatch):
    """The occupation study's batches (read as levels, plan.check_occupation_studies): no
    summary is made, none written; the runs are those of a summarised batch, bit for bit;
    a killed job's checkpoints and the previous file are reused as for any batch."""
    from granpipe import simulate as simulate_module

    real, calls = simulate_module.simulate_contents, []

    def dies_on_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(simulate_module, "simulate_contents", dies_on_the_second)
    with pytest.raises(KeyboardInterrupt):
        runs_only_job(tmp_path, runs(replicas=3))
    monkeypatch.setattr(simulate_module, "simulate_contents", real)
    t = runs_only_job(tmp_path, runs(replicas=3))
    assert (t.simulated, t.reused, t.analysis) == (2, 1, 0.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.nc"]
    assert (runs_only_job(tmp_path, runs(replicas=3)).simulated) == 0
    summarised = tmp_path / "summarised"
    summarised.mkdir()
    job(summarised, runs(replicas=3))
    alone, with_summaries = open_dataset(tmp_path / "runs.nc"), open_dataset(summarised / "runs.nc")
    assert "summary_key" not in alone.variables
    for name in ("energy_start", "kinetic_energy", "final_x", "run_key", "impact_count", "largest_impact_force"):
        np.testing.assert_array_equal(alone[name].values, with_summaries[name].values)


def test_runs_files_keep_impact_records_and_not_impact_rows(tmp_path):
    """No summary and no figure reads a run's per-impact rows: a batch file keeps the
    per-period records (in their own types) and says that the rows are not stored;
    the records are those of the run that the kernel returned."""
    from granpipe.scene import Scene
    from granpipe.simulate import simulate
    from granpipe.starts import replica_scene

    job(tmp_path, runs(replicas=2))
    stored = open_dataset(tmp_path / "runs.nc")
    assert "impact_time" not in stored.variables and batchfile.IMPACT_ROWS_ATTR in stored.attrs
    direct = simulate(replica_scene(Scene.from_dict(SCENE), REPLICAS["seed"], 1, 1.0), progress=False)
    compact = batchfile.unpack(stored, "G20_r1")
    for var in ("impact_count", "largest_impact_phase", "largest_impact_force", "kinetic_energy"):
        assert compact[var].dtype == direct[var].dtype, var
        np.testing.assert_array_equal(compact[var].values, direct[var].values)
    assert batchfile.IMPACT_ROWS_ATTR in compact.attrs and "impact_time" in direct


def test_a_summarised_job_reuses_a_run_of_a_batch_of_runs_alone(tmp_path):
    """A scan that another study comes to hold is summarised from the runs it has:
    none is made again, and the summaries are those of runs simulated for them."""
    runs_only_job(tmp_path, runs())
    t = job(tmp_path, runs())
    assert (t.simulated, t.reused) == (0, 2)
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    job(fresh, runs())
    a, b = open_dataset(tmp_path / "summaries.nc"), open_dataset(fresh / "summaries.nc")
    for name in ("E_t", "n_resonant", "mean_impact_phase", "state_end"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
