"""Every count of the config held to its limit at parse time, before any job.

Counts are multiplied, never listed, so a count typed wrong (``replicas:
1000000000``) is refused at once instead of filling the memory while the job
graph is built. Each refusal is a ConfigError that names the study and the key:

- a study's runs (points x replicas, its sweeps' steps with their seeds) and
  Fig. 8's ladders' runs: at most ``limits.runs_per_study``;
- a continuation step's scene, and every ladder setting's, as granpipe.scene
  takes it (``periods_per_step`` is a step's ``integration.periods``);
- the memory of every run (granpipe.resources): at most the share
  :data:`granpipe.resources.AVAILABLE_FRACTION` of its rule's ``mem_mb``
  (resources.simulate, .continuation, .accuracy). A continued step also spans
  the periods before it: the last step of the longest sweep is sized.

granpipe.resources loads numba's configuration (about half a second); the
memory of distinct scenes only is estimated, each once.
"""

from __future__ import annotations

import json
from typing import Mapping, Sequence

from granpipe.scene import Scene, SceneError
from granpipe.workflow.config import ConfigError, key, runs_per_study_limit


def _max_replicas(points: int, continuation: Mapping | None, limit: int) -> int:
    """The most replicas a study of ``points`` points may have within ``limit`` runs."""
    if continuation is None:
        return limit // points
    directions = len(continuation["directions"])
    per_replica = points * (1 + directions if continuation["seeds"] else 1)
    return max(0, (limit - points * directions) // per_replica)


def study_runs(points: int, replicas: int, continuation: Mapping | None) -> int:
    """Runs of a study: every replica of every point, and each sweep's steps, each
    continuing the branch and, with seeds, one state per replica at most."""
    runs = points * replicas
    if continuation is not None:
        runs += points * len(continuation["directions"]) * (1 + (replicas if continuation["seeds"] else 0))
    return runs


def check_runs(config: Mapping, points_of: Mapping[str, Sequence]) -> None:
    limit = runs_per_study_limit(config)
    for name, study in config["studies"].items():
        points, replicas = len(points_of[name]), study.get("replicas", 1)
        runs = study_runs(points, replicas, study.get("continuation"))
        if runs > limit:
            most = _max_replicas(points, study.get("continuation"), limit)
            allowed = (f"the study allows replicas in [1, {most}]" if most else
                       "not even one replica fits: raise limits.runs_per_study")
            raise ConfigError(
                f"{key('studies', name, 'replicas')} = {replicas}: {points} points make {runs} runs"
                f"{' with their sweeps' if 'continuation' in study else ''}, more than "
                f"limits.runs_per_study = {limit}; {allowed}")


def _memory_limit(config: Mapping, rule: str) -> tuple[int, str]:
    from granpipe.resources import AVAILABLE_FRACTION, MB

    mem_mb = config["resources"][rule]["mem_mb"]
    return int(AVAILABLE_FRACTION * mem_mb * MB), f"{AVAILABLE_FRACTION:g} of resources.{rule}.mem_mb = {mem_mb}"


def _memory_refusal(where: str, what: str, scene: Scene, limit: tuple[int, str], first_period: int = 0) -> None:
    from granpipe.resources import MB, estimate_memory

    estimate = estimate_memory(scene, first_period)
    if estimate.total_bytes <= limit[0]:
        return
    largest = sorted(estimate.by_recording().items(), key=lambda item: -item[1])[:2]
    parts = "; ".join(f"{name} {nbytes / MB:.6g} MB ({estimate.sized_by[name]})" for name, nbytes in largest)
    raise ConfigError(
        f"{where}: {what} needs about {estimate.total_bytes / MB:.6g} MB of memory, more than "
        f"{limit[0] / MB:.6g} MB ({limit[1]}; the rest is the interpreter's, numba's and netCDF's, "
        f"granpipe.resources). Largest parts: {parts}")


def _distinct(scenes: Mapping) -> dict[str, tuple]:
    """{a scene's JSON without its drive and tube (which size nothing): (one point, its scene)}."""
    out = {}
    for point, scene in scenes.items():
        sized = {section: value for section, value in scene.items() if section not in ("drive", "tube")}
        sized["f"] = scene["drive"]["frequency_Hz"]   # trajectory samples per period
        out.setdefault(json.dumps(sized, sort_keys=True), (point, scene))
    return out


def check_run_memory(config: Mapping, points_of: Mapping[str, Sequence], scenes: Mapping) -> None:
    """Every point's run within resources.simulate.mem_mb; named by the first study that has it."""
    from granpipe.workflow.plan import point_label

    limit = _memory_limit(config, "simulate")
    study_of = {}
    for name, points in points_of.items():
        for point in points:
            study_of.setdefault(point, name)
    for point, scene in _distinct(scenes).values():
        _memory_refusal(f"studies.{study_of[point]} (scene, observables)",
                        f"the run at {point_label(point)}", Scene.from_dict(scene), limit)


def check_continuations(config: Mapping, points_of: Mapping[str, Sequence], scenes: Mapping) -> None:
    """Every step's scene as granpipe.scene takes it, and the memory of the last
    step of the longest sweep (the most periods before it) or of a seed."""
    from granpipe.batch import step_scene
    from granpipe.workflow.plan import point_label, scan_id

    limit = _memory_limit(config, "continuation")
    for name, study in config["studies"].items():
        settings = study.get("continuation")
        if settings is None:
            continue
        where = key("studies", name, "continuation", "periods_per_step")
        per_step = settings["periods_per_step"]
        scans: dict[str, int] = {}
        for point in points_of[name]:
            scans[scan_id(point)] = scans.get(scan_id(point), 0) + 1
        steps = max(scans.values())
        for point, scene in _distinct({p: scenes[p] for p in points_of[name]}).values():
            try:
                step = step_scene(Scene.from_dict(scene), settings)
            except SceneError as err:
                raise ConfigError(f"{where} = {per_step}: a step's scene (its integration.periods, "
                                  f"transient_periods = window[0]) is refused: {err}") from None
            # a branch's last step follows steps - 1 steps; a seed follows a run of the point
            first = max((steps - 1) * per_step, scene["integration"]["periods"])
            _memory_refusal(f"{where} = {per_step}", f"a sweep's step at {point_label(point)} after "
                            f"{first} periods ({steps} steps of the longest sweep)", step, limit, first)


def check_accuracy(config: Mapping) -> None:
    """Fig. 8's ladders (granpipe.accuracy.check_ladders) and their runs' memory."""
    from granpipe.accuracy import check_ladders

    accuracy = config["accuracy"]
    try:
        scenes = check_ladders(accuracy["collisions"], accuracy["steady_state"], runs_per_study_limit(config))
    except SceneError as err:
        raise ConfigError(f"accuracy.{err}") from None
    limit = _memory_limit(config, "accuracy")
    for where, scene in scenes.items():
        _memory_refusal(f"accuracy.{where}", "a run of the ladder", scene, limit)


def check_counts(config: Mapping, points_of: Mapping[str, Sequence], scenes: Mapping) -> None:
    """All of the above, cheapest first."""
    check_runs(config, points_of)
    check_continuations(config, points_of, scenes)
    check_run_memory(config, points_of, scenes)
    check_accuracy(config)
