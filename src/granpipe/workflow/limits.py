"""Every count of the config held to its limit at parse time, before any job.

Counts are multiplied, never listed, so a count typed wrong (``replicas:
1000000000``) is refused at once instead of filling the memory while the job
graph is built. Each refusal is a ConfigError that names the study and the key:

- a study's runs (points x replicas, its sweeps' steps with their seeds) and
  Fig. 8's ladders' runs: at most ``limits.runs_per_study``;
- a continuation step's periods (``periods_per_step``, a step's
  ``integration.periods``) as granpipe.scene takes them;
- every ladder setting's scene, and the ladders' counts (granpipe.counts).

Like the rest of the parse step it imports nothing heavy (no numpy, numba or
xarray). Every run's memory, against its job's, is held in
granpipe.workflow.memory.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from granpipe.scene import PERIODS_MAX, SceneError, integer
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


def check_continuation_periods(config: Mapping) -> None:
    """A step runs periods_per_step periods: granpipe.scene's integration.periods bound."""
    for name, study in config["studies"].items():
        if "continuation" in study:
            where = key("studies", name, "continuation", "periods_per_step")
            try:
                integer(2, PERIODS_MAX).check(where, study["continuation"]["periods_per_step"])
            except SceneError as err:
                raise ConfigError(f"{err} (a step's integration.periods)") from None


def check_accuracy(config: Mapping) -> None:
    """Fig. 8's ladders (granpipe.counts.check_ladders)."""
    from granpipe.counts import check_ladders

    accuracy = config["accuracy"]
    try:
        check_ladders(accuracy["collisions"], accuracy["steady_state"], runs_per_study_limit(config))
    except SceneError as err:
        raise ConfigError(f"accuracy.{err}") from None


def check_counts(config: Mapping, points_of: Mapping[str, Sequence]) -> None:
    check_runs(config, points_of)
    check_continuation_periods(config)
    check_accuracy(config)
