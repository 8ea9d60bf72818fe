"""What one workflow job computes: a batch of runs and their summaries.

A job simulates each run of its batch and summarises it in one process (the
start-up of a job costs seconds, more than most runs), and writes each result
to its own file. Every result goes through the store (granpipe.store): a
run is keyed by its scene (its start included), the attributes that say how
it started and the digest of the simulation code; a summary by its run's key,
the analysis code and the windows. A job rerun because one of its runs
changed therefore recomputes only that run and its summary.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Mapping

from granpipe import store
from granpipe.datasets import CorruptDatasetError, open_dataset, write_netcdf
from granpipe.scene import Scene
from granpipe.starts import replica_attrs, replica_scene


def readable(path: Path) -> bool:
    """A stored result can be used: it opens and its data pass their checksums."""
    try:
        open_dataset(path)
    except (CorruptDatasetError, OSError):
        return False
    return True


def stored_run(store_root: str | Path, recipe: dict, path: Path, scene: Scene,
               attrs: Mapping[str, object], continue_from=None) -> str:
    """Place the run of ``recipe`` at ``path``, simulating it if the store lacks it; its key."""
    from granpipe.simulate import simulate

    def make(entry: Path) -> None:
        ds = simulate(scene, progress=False) if continue_from is None else simulate(
            scene, progress=False, continue_from=continue_from)
        ds.attrs.update(attrs)
        write_netcdf(ds, entry)

    made = store.fetch_or_make(store_root, "runs", recipe, path, make, readable)
    print(f"{path.name}: {'simulated' if made else 'from the store'}", file=sys.stderr)
    return store.recipe_key(recipe)


def stored_summary(store_root: str | Path, run_key: str, run_path: Path, path: Path,
                   analysis: Mapping[str, object], code: str) -> None:
    """Place the summary of the run at ``run_path`` (key ``run_key``), computing it if needed."""
    from granpipe.analysis import summarize_run

    recipe = {"kind": "summary", "run": run_key, "code": code, **dict(analysis)}

    def make(entry: Path) -> None:
        write_netcdf(summarize_run(open_dataset(run_path), **analysis), entry)

    store.fetch_or_make(store_root, "summaries", recipe, path, make, readable)


def replica_batch(runs: Mapping[str, Mapping], runs_dir: str | Path, summaries_dir: str | Path,
                  replicas: Mapping[str, object], analysis: Mapping[str, object],
                  sources: Mapping[str, str], store_root: str | Path) -> None:
    """Simulate and summarise every run of a batch.

    ``runs``: {file name: {"scene": scene dict, "replica": r}}; ``replicas``:
    the config's seed and velocity_scale; ``analysis``: summarize_run's
    windows; ``sources``: the code digests of the simulation and the analysis.
    """
    runs_dir, summaries_dir = Path(runs_dir), Path(summaries_dir)
    runs_dir.mkdir(parents=True, exist_ok=True)
    summaries_dir.mkdir(parents=True, exist_ok=True)
    seed, scale = int(replicas["seed"]), float(replicas["velocity_scale"])
    for name, spec in runs.items():
        start = time.perf_counter()
        replica = int(spec["replica"])
        scene = replica_scene(Scene.from_dict(spec["scene"]), seed, replica, scale)
        attrs = {"start_origin": "replica", **replica_attrs(seed, replica, scale)}
        recipe = {"kind": "run", "scene": scene.to_dict(), "attrs": attrs, "code": sources["simulation"]}
        key = stored_run(store_root, recipe, runs_dir / name, scene, attrs)
        stored_summary(store_root, key, runs_dir / name, summaries_dir / name, analysis, sources["analysis"])
        print(f"{name}: {time.perf_counter() - start:.2f} s", file=sys.stderr)


def step_scene(point_scene: Scene, continuation: Mapping[str, object]) -> Scene:
    """A continuation step's scene: the point's, run for ``periods_per_step``
    with impacts recorded from the step's analysis window on, no trajectory."""
    return point_scene.replace(
        integration={"periods": int(continuation["periods_per_step"]),
                     "transient_periods": int(continuation["window"][0]), "duration_s": None},
        observables={"trajectory_windows": []},
        initial={"positions_m": None, "velocities_m_s": None})


def step_analysis(continuation: Mapping[str, object]) -> dict[str, tuple[int, int]]:
    return {"window": tuple(continuation["window"]), "energy_window": tuple(continuation["energy_window"])}


def seeds_of(step: Mapping[str, object], min_state_periods: int) -> dict[str, dict]:
    """{state label: seed}: one replica per distinct resolved state at the previous
    Gamma, the lowest-numbered one (granpipe.analysis.states)."""
    from granpipe.analysis.states import run_outcome

    chosen: dict[str, dict] = {}
    for seed in step["seeds"]:
        outcome = run_outcome(open_dataset(seed["summary"]), min_state_periods)
        if outcome.resolved and outcome.label not in chosen:
            chosen[outcome.label] = seed
    return chosen


def continuation_sweep(steps: list[Mapping], direction: str, continuation: Mapping[str, object],
                       folder: str | Path, min_state_periods: int, sources: Mapping[str, str],
                       store_root: str | Path) -> None:
    """One continuation sweep (granpipe.workflow.plan.Sweep), in one job.

    ``steps`` in sweep order, each {"Gamma", "scene", "seeds"}: the branch
    starts from the paper's start at the first step and continues every later
    step from the previous step's final state at the new Gamma; each state
    that the seeds (replica runs and summaries of the previous Gamma) ended in
    is continued at the new Gamma as well. Runs and summaries go to
    ``folder``/runs and ``folder``/summaries, G<Gamma>_branch.nc and
    G<Gamma>_seed<k>.nc.
    """
    from granpipe.simulate import final_state_digest

    runs_dir, summaries_dir = Path(folder) / "runs", Path(folder) / "summaries"
    runs_dir.mkdir(parents=True, exist_ok=True)
    summaries_dir.mkdir(parents=True, exist_ok=True)
    analysis = step_analysis(continuation)
    parent = None
    previous_gamma = None
    for index, step in enumerate(steps):
        start = time.perf_counter()
        scene = step_scene(Scene.from_dict(step["scene"]), continuation)
        origin = "the paper's start" if parent is None else final_state_digest(parent)
        attrs = {"start_origin": "continuation", "direction": direction, "continuation_step": index,
                 "continued_from": origin}
        name = f"G{step['Gamma']:g}_branch.nc"
        recipe = {"kind": "continuation", "scene": scene.to_dict(), "attrs": attrs, "code": sources["simulation"]}
        key = stored_run(store_root, recipe, runs_dir / name, scene, attrs, continue_from=parent)
        stored_summary(store_root, key, runs_dir / name, summaries_dir / name, analysis, sources["analysis"])
        for k, (label, seed) in enumerate(seeds_of(step, min_state_periods).items()):
            seed_run = open_dataset(seed["run"])
            attrs = {"start_origin": "seed", "direction": direction, "seed_state": label,
                     "seed_Gamma": previous_gamma, "seed_replica": int(seed_run.attrs.get("replica", 0)),
                     "continued_from": final_state_digest(seed_run)}
            seed_name = f"G{step['Gamma']:g}_seed{k}.nc"
            recipe = {"kind": "seed", "scene": scene.to_dict(), "attrs": attrs, "code": sources["simulation"]}
            key = stored_run(store_root, recipe, runs_dir / seed_name, scene, attrs, continue_from=seed_run)
            stored_summary(store_root, key, runs_dir / seed_name, summaries_dir / seed_name, analysis,
                           sources["analysis"])
        parent = open_dataset(runs_dir / name)
        previous_gamma = float(step["Gamma"])
        print(f"step {index}, Gamma = {step['Gamma']:g}: {time.perf_counter() - start:.2f} s", file=sys.stderr)
