"""Every run of the config held to the memory of its job, at parse time.

granpipe.resources estimates a run's memory from its scene alone: the
kernel's arrays and the Dataset made of them, every buffer full. The runs of a
study differ only in where they start (its replicas), so its largest run is
that of one of its points' scenes, each estimated once; a point several
studies share records what all of them ask for. A continuation sweep's runs
are its points' step scenes (granpipe.workflow.plan.step_scene), each
continued from a parent whose periods its per-period arrays span as well: the
branch's k-th step after k steps of ``periods_per_step``, a seeded run after a
replica run of the previous point. Runs are never listed: a point's worst run
is the one that continues the most periods.

A run may plan to use :data:`granpipe.resources.AVAILABLE_FRACTION` of its
job's ``mem_mb`` (``resources.simulate``, ``resources.continuation``), the
share of the available memory that granpipe.resources gives a run: the rest is
the interpreter's, numba's and the netCDF library's. This bounds each run
alone. A job also keeps its batch's finished runs until it writes them, but
their Datasets hold what the runs recorded, which a sum of full-buffer
estimates would overstate many times over.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from granpipe.resources import AVAILABLE_FRACTION, MB, MemoryEstimate, estimate_memory, largest_parts
from granpipe.scene import Scene, SceneError
from granpipe.workflow.config import ConfigError
from granpipe.workflow.plan import Point, point_label, scan_id, step_scene


def _size_key(point: Point, scene: Scene) -> tuple[str, str]:
    """What sizes a point's runs: the points of a scan (granpipe.workflow.plan)
    differ only in Gamma, which sizes nothing, and in what their studies record."""
    return scan_id(point), repr(scene.observables)


def job_bound_bytes(config: Mapping, rule: str) -> int:
    """Bytes one run of a ``rule`` job may plan to use."""
    return int(AVAILABLE_FRACTION * config["resources"][rule]["mem_mb"] * MB)


def _estimate(scene: Scene, first_period: int, point: Point, studies: str) -> MemoryEstimate:
    try:
        return estimate_memory(scene, first_period)
    except SceneError as err:   # the trajectory's samples beyond the buffer's capacity
        raise ConfigError(f"scene.{err} (at {point_label(point)} of studies {studies})") from None


def _refuse(where: str, what: str, estimate: MemoryEstimate, config: Mapping, rule: str) -> ConfigError:
    mem_mb = config["resources"][rule]["mem_mb"]
    needed = math.ceil(estimate.total_bytes / AVAILABLE_FRACTION / MB)
    return ConfigError(
        f"{where}: {what} needs about {estimate.total_bytes / MB:.6g} MB of memory "
        f"(largest parts: {largest_parts(estimate)}), more than {AVAILABLE_FRACTION:g} of "
        f"resources.{rule}.mem_mb = {mem_mb} ({job_bound_bytes(config, rule) / MB:.6g} MB; the rest is the "
        f"interpreter's, numba's and the netCDF library's): shorten the runs or record less, or raise "
        f"resources.{rule}.mem_mb to at least {needed}")


def check_study_runs(config: Mapping, points_of: Mapping[str, Sequence[Point]],
                     scenes: Mapping[Point, Scene]) -> None:
    """Each study's largest run within a simulate job's bound."""
    bound = job_bound_bytes(config, "simulate")
    estimates: dict[tuple[str, str], tuple[Point, MemoryEstimate]] = {}
    for name, points in points_of.items():
        largest = None
        for point in points:
            size = _size_key(point, scenes[point])
            if size not in estimates:
                estimates[size] = (point, _estimate(scenes[point], 0, point, name))
            if largest is None or estimates[size][1].total_bytes > largest[1].total_bytes:
                largest = estimates[size]
        if largest is not None and largest[1].total_bytes > bound:
            raise _refuse(f"studies.{name}", f"a run ({point_label(largest[0])})", largest[1], config, "simulate")


def _continued_periods(i: int, n: int, settings: Mapping, replica_periods: int) -> tuple[int, str]:
    """The most periods a run at the i-th of a scan's n points (by Gamma) continues,
    and which run that is: the branch's step, or a seeded run."""
    steps = max(i if direction == "up" else n - 1 - i for direction in settings["directions"])
    periods, how = steps * settings["periods_per_step"], (
        f"step {steps} of the branch along the scan's {n} Gamma values, continued after {steps} x "
        f"periods_per_step = {settings['periods_per_step']} periods")
    seeded = settings["seeds"] and any(i > 0 if d == "up" else i < n - 1 for d in settings["directions"])
    if seeded and replica_periods > periods:
        periods, how = replica_periods, (f"a seeded run, continued after a replica run of "
                                         f"integration.periods = {replica_periods} at the previous Gamma")
    return periods, how


def check_sweep_runs(config: Mapping, points_of: Mapping[str, Sequence[Point]],
                     scenes: Mapping[Point, Scene]) -> None:
    """Each continuation study's largest sweep run within a continuation job's bound."""
    bound = job_bound_bytes(config, "continuation")
    for name, study in config["studies"].items():
        settings = study.get("continuation")
        if settings is None:
            continue
        scans: dict[str, list[Point]] = {}
        for point in points_of[name]:
            scans.setdefault(scan_id(point), []).append(point)
        runs: dict[tuple[str, str], tuple[int, Point, str]] = {}   # the longest continued, by size
        for points in scans.values():
            points.sort()
            for i, point in enumerate(points):
                periods, how = _continued_periods(i, len(points), settings,
                                                  scenes[point].integration.periods)
                size = _size_key(point, scenes[point])
                if size not in runs or periods > runs[size][0]:
                    runs[size] = (periods, point, how)
        worst: tuple[Point, str, MemoryEstimate] | None = None
        for periods, point, how in runs.values():
            estimate = _estimate(step_scene(scenes[point], settings), periods, point, name)
            if worst is None or estimate.total_bytes > worst[2].total_bytes:
                worst = (point, how, estimate)
        if worst is not None and worst[2].total_bytes > bound:
            point, how, estimate = worst
            raise _refuse(f"studies.{name}.continuation", f"a sweep's run ({point_label(point)}: {how})",
                          estimate, config, "continuation")


def check_memory(config: Mapping, points_of: Mapping[str, Sequence[Point]],
                 scenes: Mapping[Point, Scene]) -> None:
    check_study_runs(config, points_of, scenes)
    check_sweep_runs(config, points_of, scenes)
