"""What one workflow job computes: a batch of runs and their summaries.

A job simulates each run of its batch and summarises it in one process (the
start-up of a job costs seconds, more than most runs). The summary is made
from the run the kernel returned, in memory; the job writes two files, the
batch's runs and the batch's summaries, each one dataset along ``run``
(granpipe.batchfile), once, at its end, and reads neither back. Runs and
summaries travel as :class:`granpipe.variables.Contents`, not Datasets: the
only Dataset a job makes is each file's.

Every run has a key (granpipe.store.recipe_key): its scene (its start
included), the attributes that say how it started and the digest of the
simulation code; a summary's key adds the analysis code and the windows. A
job reuses every run and summary whose key it finds in the batch's previous
files (the rule's outputs are Snakemake ``update`` files, kept until the job
replaces them) or in its checkpoint folder, where each run is kept as soon
as it is made and which the job removes once its files are written. So a
batch rerun because one of its runs changed, or because more replicas were
asked for, or after the job was killed, simulates only the runs it lacks.

A batch whose studies read only its runs (the studies read as levels, such as
the occupation study: granpipe.workflow.plan.check_occupation_studies) is
simulated without summaries (:func:`replica_batch` with no summaries file): a summary of a 20,000-period
run cost up to 1.7 times its kernel (the change-point search grows with the
square of the run's length where the run does not switch).

A runs file keeps each run's per-period impact records and not its per-impact
rows (granpipe.batchfile, ``impacts="records"``): no summary and no figure
reads the rows (a summary made from a run without them is the same, bit for
bit: tests/test_store.py), and they were most of the file and of its write
(the occupation study's files: 887 MB -> 543 MB, 77 -> 47 B a period). A
replica re-simulated from its file (``granpipe simulate --scene-of FILE::RUN``) has them
again.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import xarray as xr

from granpipe import batchfile
from granpipe.datasets import CorruptDatasetError, open_dataset, write_netcdf
from granpipe.scene import Scene
from granpipe.starts import replica_attrs, replica_scene
from granpipe.store import recipe_key
from granpipe.variables import Contents
from granpipe.workflow.plan import step_scene


@dataclass
class Timings:
    """Seconds a job spent in each part (benchmarks/bench_overhead.py reads them)."""

    kernel: float = 0.0
    simulate: float = 0.0
    analysis: float = 0.0
    io: float = 0.0
    simulated: int = 0
    reused: int = 0
    names: list = field(default_factory=list)


class Results:
    """The runs and summaries of one job, by key: what it may reuse and what it made
    (``summaries_path`` None: the runs only, unsummarised)."""

    def __init__(self, runs_path: Path, summaries_path: Path | None, checkpoints: Path, timings: Timings):
        self.checkpoints, self.timings = checkpoints, timings
        start = time.perf_counter()
        self.previous = _previous(runs_path, summaries_path)
        self.kept = batchfile.load_checkpoints(checkpoints)
        timings.io += time.perf_counter() - start
        self.runs: dict[str, Contents | xr.Dataset] = {}
        self.summaries: dict[str, Contents | xr.Dataset] = {}
        self.index: dict[str, dict] = {}

    def get(self, name: str, run_key: str, summary_key: str | None, make_run: Callable[[], Contents],
            summarise: Callable[[Contents | xr.Dataset], Contents] | None,
            index: Mapping[str, object]) -> Contents | xr.Dataset:
        """The run ``name`` (reused by key, else made) with its summary (none where
        ``summarise`` is None); the run."""
        t = self.timings
        run, summary = self._found(run_key, summary_key)
        made = run is None
        if made:
            start = time.perf_counter()
            run = make_run()
            t.simulate += time.perf_counter() - start
            t.kernel += float(run.attrs.get("wall_clock_s", 0.0))
            t.simulated += 1
            print(f"{name}: simulated", file=sys.stderr)
        else:
            t.reused += 1
            print(f"{name}: reused", file=sys.stderr)
        if summarise is not None and summary is None:
            start = time.perf_counter()
            summary = summarise(run)
            t.analysis += time.perf_counter() - start
            made = True
        if made:
            start = time.perf_counter()
            parts = {"run": run, "key": _key_dataset(summary_key)}
            if summary is not None:
                parts["summary"] = summary
            batchfile.save_checkpoint(self.checkpoints, run_key, parts)
            t.io += time.perf_counter() - start
        self.runs[name] = run
        self.index[name] = {**index, "run_key": run_key}
        if summarise is not None:
            self.summaries[name] = summary
            self.index[name]["summary_key"] = summary_key
        t.names.append(name)
        return run

    def _found(self, run_key: str, summary_key: str | None):
        kept = self.kept.get(run_key)
        if kept is not None:
            same = summary_key is not None and str(kept["key"].attrs.get("summary_key")) == summary_key
            return kept["run"], kept.get("summary") if same else None
        if run_key in self.previous:
            start = time.perf_counter()
            run, summary = self.previous[run_key](summary_key)
            self.timings.io += time.perf_counter() - start
            return run, summary
        return None, None

    def write(self, runs_path: Path, summaries_path: Path | None, title: str) -> None:
        """Both batch files (the runs' alone where ``summaries_path`` is None; the runs'
        impacts as per-period records), atomically; then the checkpoints go."""
        start = time.perf_counter()
        write_netcdf(batchfile.pack(self.runs, self.index, f"granpipe runs: {title}", impacts="records"),
                     runs_path)
        if summaries_path is not None:
            write_netcdf(batchfile.pack(self.summaries, self.index, f"granpipe summaries: {title}"),
                         summaries_path)
        batchfile.remove_checkpoints(self.checkpoints)
        self.timings.io += time.perf_counter() - start


def _key_dataset(summary_key: str | None) -> Contents:
    return Contents({}, (), {} if summary_key is None else {"summary_key": summary_key})


def _previous(runs_path: Path, summaries_path: Path | None) -> dict[str, Callable]:
    """{run key: (summary key -> (run, summary or None))} from a batch's previous files;
    a damaged or missing file offers nothing (its runs are made again)."""
    try:
        runs = batchfile.load_batch(runs_path)
    except FileNotFoundError:
        return {}
    except (CorruptDatasetError, OSError) as err:
        print(f"granpipe: {err}; its runs are made again", file=sys.stderr)
        return {}
    summaries, summary_keys = None, {}
    if summaries_path is not None:
        try:
            summaries = batchfile.load_batch(summaries_path)
            summary_keys = dict(zip(batchfile.run_names(summaries),
                                    (str(k) for k in summaries["summary_key"].values)))
        except (CorruptDatasetError, OSError, KeyError):
            summaries, summary_keys = None, {}
    names = batchfile.run_names(runs)
    out = {}
    for name, key in zip(names, (str(k) for k in runs["run_key"].values)):
        def reuse(summary_key, name=name):
            same = summary_key is not None and summary_keys.get(name) == summary_key
            summary = batchfile.unpack(summaries, name) if same else None
            return batchfile.unpack(runs, name), summary
        out[key] = reuse
    return out


def _summariser(analysis: Mapping[str, object], scene: Scene) -> Callable[[Contents | xr.Dataset], Contents]:
    """summarize_run's summary of a run of ``scene`` (carried, not read back from the run)."""
    from granpipe.analysis.summary import summary_contents

    return lambda run: summary_contents(run, **analysis, scene=scene)


def _simulator(scene: Scene, attrs: Mapping[str, object], continue_from=None) -> Callable[[], Contents]:
    def make() -> Contents:
        from granpipe.simulate import simulate_contents

        run = simulate_contents(scene, progress=False, continue_from=continue_from)
        run.attrs.update(attrs)
        return run
    return make


def _number(value) -> float:
    return float("nan") if value is None else float(value)


def summary_key(run_key: str, analysis: Mapping[str, object], code: str) -> str:
    return recipe_key({"kind": "summary", "run": run_key, "code": code, **dict(analysis)})


def replica_batch(runs: Mapping[str, Mapping], runs_path: str | Path, summaries_path: str | Path | None,
                  replicas: Mapping[str, object], analysis: Mapping[str, object] | None,
                  sources: Mapping[str, str], checkpoints: str | Path) -> Timings:
    """Simulate and summarise every run of a batch; its timings.

    ``runs``: {run name: {"scene": scene dict, "replica": r}}; ``replicas``:
    the config's seed and velocity_scale; ``analysis``: summarize_run's
    windows; ``sources``: the code digests of the simulation and the analysis;
    ``checkpoints``: the folder that keeps finished runs until the files are written.
    ``summaries_path`` None (and ``analysis`` None): the runs only, for a batch
    whose studies read its runs alone (granpipe.workflow.plan.check_occupation_studies).
    """
    runs_path = Path(runs_path)
    summaries_path = None if summaries_path is None else Path(summaries_path)
    timings = Timings()
    results = Results(runs_path, summaries_path, Path(checkpoints), timings)
    seed, scale = int(replicas["seed"]), float(replicas["velocity_scale"])
    summarised = summaries_path is not None
    points: dict[str, Scene] = {}    # a point's replicas share its scene: validated once
    for name, spec in runs.items():
        replica = int(spec["replica"])
        text = json.dumps(spec["scene"], sort_keys=True)
        if text not in points:
            points[text] = Scene.from_dict(spec["scene"])
        scene = replica_scene(points[text], seed, replica, scale)
        attrs = {"start_origin": "replica", **replica_attrs(seed, replica, scale)}
        key = recipe_key({"kind": "run", "scene": scene.to_dict(), "attrs": attrs, "code": sources["simulation"]})
        point = {"Gamma": _number(scene.drive.Gamma), "phi": _number(scene.tube.phi), "N": scene.grains.N,
                 "f": scene.drive.frequency_Hz, "replica": replica}
        results.get(name, key, summary_key(key, analysis, sources["analysis"]) if summarised else None,
                    _simulator(scene, attrs), _summariser(analysis, scene) if summarised else None, point)
    results.write(runs_path, summaries_path, runs_path.stem)
    print(f"{timings.simulated} simulated, {timings.reused} reused; kernel {timings.kernel:.2f} s, "
          f"analysis {timings.analysis:.2f} s, I/O {timings.io:.2f} s", file=sys.stderr)
    return timings


def step_analysis(continuation: Mapping[str, object]) -> dict[str, tuple[int, int]]:
    return {"window": tuple(continuation["window"]), "energy_window": tuple(continuation["energy_window"])}


def seeds_of(step: Mapping[str, object], min_state_periods: int) -> dict[str, dict]:
    """{state label: seed}: one replica per distinct resolved state at the previous
    Gamma, the lowest-numbered one (granpipe.analysis.states)."""
    from granpipe.analysis.states import run_outcome

    chosen: dict[str, dict] = {}
    summaries = batchfile.open_runs([seed["summary"] for seed in step["seeds"]])
    for seed, summary in zip(step["seeds"], summaries):
        outcome = run_outcome(summary, min_state_periods)
        if outcome.resolved and outcome.label not in chosen:
            chosen[outcome.label] = seed
    return chosen


def continuation_sweep(steps: list[Mapping], direction: str, continuation: Mapping[str, object],
                       runs_path: str | Path, summaries_path: str | Path, min_state_periods: int,
                       sources: Mapping[str, str], checkpoints: str | Path) -> Timings:
    """One continuation sweep (granpipe.workflow.plan.Sweep), in one job.

    ``steps`` in sweep order, each {"Gamma", "scene", "seeds"}: the branch
    starts from the paper's start at the first step and continues every later
    step from the previous step's final state (in memory) at the new Gamma;
    each state that the seeds (replica runs and summaries of the previous
    Gamma, ``file::name``) ended in is continued at the new Gamma as well.
    Runs are named G<Gamma>_branch and G<Gamma>_seed<k> in both files.
    """
    from granpipe.simulate import final_state_digest

    runs_path, summaries_path = Path(runs_path), Path(summaries_path)
    timings = Timings()
    results = Results(runs_path, summaries_path, Path(checkpoints), timings)
    analysis = step_analysis(continuation)
    parent = None
    previous_gamma = None
    for index, step in enumerate(steps):
        start = time.perf_counter()
        scene = step_scene(Scene.from_dict(step["scene"]), continuation)
        origin = "the paper's start" if parent is None else final_state_digest(parent)
        attrs = {"start_origin": "continuation", "direction": direction, "continuation_step": index,
                 "continued_from": origin}
        key = recipe_key({"kind": "continuation", "scene": scene.to_dict(), "attrs": attrs,
                          "code": sources["simulation"]})
        where = {"Gamma": float(step["Gamma"]), "step": index, "seed": -1}
        branch = results.get(f"G{step['Gamma']:g}_branch", key, summary_key(key, analysis, sources["analysis"]),
                             _simulator(scene, attrs, parent), _summariser(analysis, scene), where)
        for k, (label, seed) in enumerate(seeds_of(step, min_state_periods).items()):
            seed_run = open_dataset(seed["run"])
            attrs = {"start_origin": "seed", "direction": direction, "seed_state": label,
                     "seed_Gamma": previous_gamma, "seed_replica": int(seed_run.attrs.get("replica", 0)),
                     "continued_from": final_state_digest(seed_run)}
            key = recipe_key({"kind": "seed", "scene": scene.to_dict(), "attrs": attrs,
                              "code": sources["simulation"]})
            results.get(f"G{step['Gamma']:g}_seed{k}", key, summary_key(key, analysis, sources["analysis"]),
                        _simulator(scene, attrs, seed_run), _summariser(analysis, scene), {**where, "seed": k})
        parent = branch
        previous_gamma = float(step["Gamma"])
        print(f"step {index}, Gamma = {step['Gamma']:g}: {time.perf_counter() - start:.2f} s", file=sys.stderr)
    results.write(runs_path, summaries_path, f"{direction} sweep")
    return timings
