"""The workflow's config, checked at parse time: schema, axes, grids, limits.

Snakemake runs this on every call (dry runs, lint, reports) and again in every
cluster job, so it imports only the standard library, yaml and jsonschema.
Every refusal is a :class:`ConfigError` whose message starts with the config
key it concerns (``studies.fig3_phase.grid.Gamma[0]``), so that the workflow
can print it as one line instead of a traceback.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import yaml

POINTS_PER_STUDY_LIMIT = 100_000
"""Default of ``limits.points_per_study``: the most points a study may have.
Making a point's scene costs about 0.3 ms at parse time, so the limit keeps
every ``snakemake`` call (and every cluster job's parse) under a minute; a
larger study is most likely a step typed wrong. The config may raise it."""

RUNS_PER_STUDY_LIMIT = 1_000_000
"""Default of ``limits.runs_per_study``: the most runs a study may make (its
points times its replicas, and its sweeps' steps with their seeds; Fig. 8's
ladders count as one study). The workflow lists every run's file name while it
builds the job graph, and a run takes 0.1 s to minutes: a million is days of
work, most likely a count typed wrong. The config may raise it."""

VALUE_DECIMALS = 6
"""Axis values are rounded to 1e-6, so that a range and a listed number that
mean the same Gamma name the same point."""


class ConfigError(ValueError):
    """A config the workflow refuses; the message starts with the key."""


def key(*parts: str | int) -> str:
    """``studies``, ``fig3_phase``, 0 -> ``studies.fig3_phase[0]``."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def validate_schema(config: Mapping[str, Any], schema_path: str | Path) -> None:
    """Check config against the JSON schema; the error names the offending key.

    Of the schema's errors the most specific one is reported (jsonschema's
    ``best_match``: inside ``anyOf`` it follows the branch that fits best).
    """
    import jsonschema
    from jsonschema.exceptions import best_match

    schema = yaml.safe_load(Path(schema_path).read_text())
    error = best_match(jsonschema.Draft202012Validator(schema).iter_errors(dict(config)))
    if error is not None:
        where = key(*error.absolute_path) or "the config"
        raise ConfigError(f"{where}: {error.message}")


def points_per_study_limit(config: Mapping[str, Any]) -> int:
    return int((config.get("limits") or {}).get("points_per_study", POINTS_PER_STUDY_LIMIT))


def runs_per_study_limit(config: Mapping[str, Any]) -> int:
    return int((config.get("limits") or {}).get("runs_per_study", RUNS_PER_STUDY_LIMIT))


def is_finite_number(value: float) -> bool:
    """math.isfinite for any number: an int too large for a float (10**400,
    which YAML reads exactly) is not finite here rather than an OverflowError."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def shown(value: float) -> str:
    """A config number as an error message shows it (an int of 400 digits cut short)."""
    return f"{value:g}" if is_finite_number(value) or not isinstance(value, int) else f"{str(value)[:12]}..."


def range_count(item: Mapping[str, float], where: str) -> int:
    """How many values ``{from, to, step}`` holds (both ends included),
    computed without listing them; refuses a range that is not one."""
    start, stop, step = item["from"], item["to"], item["step"]
    text = f"{where} = {{from: {shown(start)}, to: {shown(stop)}, step: {shown(step)}}}"
    if not all(is_finite_number(v) for v in (start, stop, step)):
        raise ConfigError(f"{text}: from, to and step must be finite numbers")
    if step <= 0:
        raise ConfigError(f"{text}: step must be > 0")
    if stop < start:
        raise ConfigError(f"{text}: the range runs backwards (to < from) and holds no value; "
                          "write the smaller end as from")
    span = (stop - start) / step
    count = round(span)
    if abs(span - count) > 1e-6 * max(1.0, span):
        last = start + math.floor(span) * step
        raise ConfigError(f"{text}: step does not divide to - from, so the range would not end at "
                          f"to; both ends are included: use to = {last:g} or {last + step:g}")
    return count + 1


def axis_values(items: Sequence, where: str, limit: int) -> list[float]:
    """Numbers and ``{from, to, step}`` ranges, sorted and unique; more than
    ``limit`` values are refused before any is listed."""
    if not items:
        raise ConfigError(f"{where}: the axis is empty; give at least one value")
    counts = [range_count(item, key(where, i)) if isinstance(item, Mapping) else 1
              for i, item in enumerate(items)]
    if sum(counts) > limit:
        raise ConfigError(f"{where}: {sum(counts)} values, more than limits.points_per_study = {limit}")
    values = set()
    for item in items:
        if isinstance(item, Mapping):
            values.update(round(item["from"] + i * item["step"], VALUE_DECIMALS)
                          for i in range(range_count(item, where)))
        elif not is_finite_number(item):
            raise ConfigError(f"{where}: {shown(item)} is not a finite number")
        else:
            values.add(round(item, VALUE_DECIMALS))
    return sorted(values)


def as_counts(values: Iterable[float]) -> list[int | float]:
    """A count axis (N): integral values as ints, so that 5.0 names the point
    N = 5; any other value is left as it is, for granpipe.scene to refuse
    (one home for what N may be)."""
    return [int(value) if value == int(value) else value for value in values]


def check_analysis_windows(analysis: Mapping[str, Sequence[float]], periods: int, transient_periods: int,
                           where: str = "analysis", length_from: str = "scene.integration") -> None:
    """The analysis windows (``where``) must lie in the recorded part of the runs
    whose length (``periods``, ``transient_periods``) ``length_from`` sets."""
    for name in ("window", "energy_window"):
        start, end = analysis[name]
        if not transient_periods <= start < end <= periods:
            raise ConfigError(
                f"{where}.{name} = {[start, end]}: needs {length_from}.transient_periods "
                f"= {transient_periods} <= start < end <= {length_from}.periods = {periods}")


def check_step_windows(continuation: Mapping[str, Any], where: str) -> None:
    """A continuation step's analysis windows must lie within the step."""
    periods = continuation["periods_per_step"]
    for name in ("window", "energy_window"):
        start, end = continuation[name]
        if not 0 <= start < end <= periods:
            raise ConfigError(f"{where}.{name} = {[start, end]}: needs 0 <= start < end <= "
                              f"{where}.periods_per_step = {periods}")
