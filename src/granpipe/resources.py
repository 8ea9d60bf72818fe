"""What a run will cost in memory, known before any work is done.

:func:`estimate_memory` sizes, from the scene alone, the kernel's arrays
(exactly those of :func:`granpipe.simulate.allocate`: grain and contact state,
per-period accumulators, the episode, impact and trajectory buffers at their
capacities) and the Dataset that :func:`granpipe.simulate.to_dataset` makes
from them (every buffer full: an upper bound). A run continued from period
P0 (``first_period``) also holds the parent's P0 rows that its per-period
arrays span (the kernels index them by absolute period), the parent's final
state it started from, and that state again as the Dataset's ``start_*``. :func:`check_memory` refuses a
scene whose estimate exceeds the limit, naming the parameters that size the
largest parts.

The limit is a property of the machine, never of the scene, and never goes
into an output:

- ``limit_bytes`` passed to :func:`check_memory` (the CLI's ``--memory-limit-mb``);
- else the environment variable ``GRANPIPE_MEMORY_LIMIT_MB``;
- else :data:`AVAILABLE_FRACTION` of the memory available now: the kernel's
  MemAvailable (/proc/meminfo), or less where the process's control group
  (a container, a SLURM job's ``--mem``) leaves less. Half, because a run
  also needs the interpreter, numba and the netCDF library, and because two
  runs at once (``snakemake -j2``) each see the same available memory.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from granpipe.kernels import layout as L
from granpipe.scene import Scene, SceneError
from granpipe.stored_state import state_nbytes

AVAILABLE_FRACTION = 0.5
"""Share of the available memory that one run may plan to use by default."""
LIMIT_VARIABLE = "GRANPIPE_MEMORY_LIMIT_MB"
MB = 1_000_000
"""Megabytes of 10^6 bytes, as Snakemake's ``mem_mb``."""
FLOAT = 8   # bytes of a float64 / int64
INT32 = 4


class ResourceError(SceneError):
    """A scene needs more memory than this machine's limit allows."""


def recorded_periods(scene: Scene) -> int:
    """Periods whose episodes and impacts are recorded (after the transient)."""
    return scene.integration.periods - scene.integration.transient_periods


def trajectory_capacity(scene: Scene) -> int:
    """Rows of the trajectory buffer: the samples the windows hold at the
    sampling interval, with a margin at each window's ends; a SceneError where
    they are more than observables.trajectory_capacity."""
    o = scene.observables
    period = 1.0 / scene.drive.frequency_Hz
    expected = sum((b - a) * period / o.trajectory_interval_s + 2 for a, b in o.trajectory_windows)
    if expected > o.trajectory_capacity:
        raise SceneError(
            f"observables.trajectory_interval_s = {o.trajectory_interval_s!r}: the windows need "
            f"{expected:.0f} samples, more than observables.trajectory_capacity = {o.trajectory_capacity}")
    return int(expected) + 1


def trajectory_rows(scene: Scene) -> int:
    """Rows of the trajectory buffer (0 when no trajectory is recorded)."""
    return trajectory_capacity(scene) if scene.observables.trajectory else 0


def _capacities(scene: Scene) -> tuple[int, int]:
    o, recorded = scene.observables, recorded_periods(scene)
    return (o.episodes_per_period * recorded if o.episodes else 0,
            o.impacts_per_period * recorded if o.impacts else 0)


def _sizing(scene: Scene, first_period: int = 0) -> dict[str, str]:
    """The parameters that size each recording, with their values, for messages."""
    g, integ, o = scene.grains, scene.integration, scene.observables
    recorded = f"{recorded_periods(scene)} recorded periods (integration.periods - .transient_periods)"
    continued = f" after the {first_period} periods of the run continued from" if first_period else ""
    return {
        "grain and contact state": f"grains.N = {g.N}",
        "per-period records": f"integration.periods = {integ.periods}{continued}",
        "episodes": f"observables.episodes_per_period = {o.episodes_per_period} x {recorded}",
        "impacts": f"observables.impacts_per_period = {o.impacts_per_period} x {recorded}",
        "trajectory": (f"{trajectory_rows(scene)} samples of grains.N = {g.N} grains "
                       f"(observables.trajectory_windows, observables.trajectory_interval_s = "
                       f"{o.trajectory_interval_s:g})"),
    }


def _kernel_state_values(n: int) -> int:
    """Values of one L.KernelState of n grains (x, v, a, contacts, detectors, scalars, counters)."""
    return 3 * n + (n + 1) * L.NCS + 2 * L.NPS + L.NKS + L.NSC


def kernel_parts(scene: Scene, first_period: int = 0) -> dict[str, int]:
    """Bytes of the arrays of :func:`granpipe.simulate.allocate`, by recording, for
    a run that starts at ``first_period`` (a continued run: the state it started
    from is kept beside the state it advances; tests/test_resources.py holds the two together)."""
    n, periods = scene.grains.N, scene.integration.periods
    episodes, impacts = _capacities(scene)
    origin = _kernel_state_values(n) if first_period else 0
    state = (L.NPARAM + _kernel_state_values(n) + origin + 2 * len(scene.observables.trajectory_windows)
             + L.NRC + L.NFT)
    return {
        "grain and contact state": state * FLOAT,
        "per-period records": (first_period + periods) * L.NPA * FLOAT,
        "episodes": episodes * L.NEP * FLOAT,
        "impacts": impacts * L.NPK * FLOAT,
        "trajectory": trajectory_rows(scene) * L.trajectory_columns(n) * FLOAT,
    }


# Bytes per row of each recording in the Dataset (variables of simulate.to_dataset).
_PER_PERIOD_ENERGY = 6 * FLOAT                  # energy_start, kinetic, elastic, wall_work x 2, dissipated
_PER_PERIOD_IMPACTS = 2 * (INT32 + 2 * FLOAT)   # impact_count, largest_impact_phase, _force per wall
_PER_IMPACT = INT32 + 4 * FLOAT + FLOAT         # wall, time, force, period (int64), phase; coordinate
_PER_EPISODE = INT32 + 7 * FLOAT + FLOAT        # contact, 7 floats; coordinate
_WALL_COORDINATE = 2 * 5 * INT32                # "left", "right" as <U5


def dataset_parts(scene: Scene, episodes: int | None = None, impacts: int | None = None,
                  samples: int | None = None, first_period: int = 0) -> dict[str, int]:
    """Bytes of the Dataset of a run that recorded ``episodes``, ``impacts``
    and trajectory ``samples`` (default: as many as the buffers hold), by
    recording; a continued run (``first_period`` > 0) also stores its start state."""
    n, periods, o = scene.grains.N, scene.integration.periods, scene.observables
    full_episodes, full_impacts = _capacities(scene)
    episodes = full_episodes if episodes is None else episodes
    impacts = full_impacts if impacts is None else impacts
    samples = trajectory_rows(scene) if samples is None else samples
    return {
        # the grain, wall and contact coordinates, and the final state (restart.py)
        "grain and contact state": (n * FLOAT + _WALL_COORDINATE + (n + 1) * FLOAT + state_nbytes(n)
                                    + (state_nbytes(n) if first_period else 0)),
        "per-period records": periods * (FLOAT + (_PER_PERIOD_ENERGY if o.energy else 0)
                                         + (_PER_PERIOD_IMPACTS if o.impacts else 0)),
        "episodes": episodes * _PER_EPISODE if o.episodes else 0,
        "impacts": impacts * _PER_IMPACT if o.impacts else 0,
        "trajectory": samples * L.trajectory_columns(n) * FLOAT if o.trajectory else 0,
    }


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a run needs, by recording: the kernel's arrays and the Dataset made from them."""

    kernel: dict[str, int]
    dataset: dict[str, int]
    sized_by: dict[str, str]

    @property
    def total_bytes(self) -> int:
        return sum(self.kernel.values()) + sum(self.dataset.values())

    def by_recording(self) -> dict[str, int]:
        return {name: self.kernel[name] + self.dataset[name] for name in self.kernel}


def estimate_memory(scene: Scene, first_period: int = 0) -> MemoryEstimate:
    """The estimate of a run of ``scene``; ``first_period``: where the run it continues ended."""
    return MemoryEstimate(kernel_parts(scene, first_period), dataset_parts(scene, first_period=first_period),
                          _sizing(scene, first_period))


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None   # "max": no limit


def cgroup_headroom_bytes(root: Path = Path("/sys/fs/cgroup"),
                          own: Path = Path("/proc/self/cgroup")) -> int | None:
    """Memory the process's control group still allows (limit minus usage), or
    None where no limit is set or none can be read. cgroup v2 (memory.max,
    memory.current) and v1 (memory.limit_in_bytes, memory.usage_in_bytes);
    the group's own folder and the mount's root (which a container shows as
    its own group) are both read, and the tighter wins."""
    try:
        lines = own.read_text().splitlines()
    except OSError:
        lines = []
    candidates = [(root, "memory.max", "memory.current"),
                  (root / "memory", "memory.limit_in_bytes", "memory.usage_in_bytes")]
    for line in lines:
        _, controllers, group = (line.split(":", 2) + ["", ""])[:3]
        if controllers == "":
            candidates.append((root / group.lstrip("/"), "memory.max", "memory.current"))
        elif "memory" in controllers.split(","):
            candidates.append((root / "memory" / group.lstrip("/"), "memory.limit_in_bytes",
                               "memory.usage_in_bytes"))
    headroom = []
    for folder, limit_name, usage_name in candidates:
        limit, usage = _read_int(folder / limit_name), _read_int(folder / usage_name)
        if limit is not None and usage is not None and limit < 2**62:   # v1 writes ~2^63 for none
            headroom.append(max(0, limit - usage))
    return min(headroom) if headroom else None


def available_bytes(meminfo: Path = Path("/proc/meminfo")) -> int | None:
    """Memory available to a new process now: MemAvailable, or the physical
    memory where the system has no /proc/meminfo; None where neither is known."""
    try:
        for line in meminfo.read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def parse_limit_mb(text: object, source: str) -> int:
    """A limit in MB (a positive finite number) as bytes; ``source`` names it in errors."""
    try:
        mb = float(text)
    except (TypeError, ValueError):
        mb = math.nan
    if not (math.isfinite(mb) and mb > 0):
        raise ResourceError(f"{source} = {text!r}: must be a number > 0 [MB]")
    return int(mb * MB)


def memory_limit_bytes(environ: Mapping[str, str] = os.environ) -> tuple[int | None, str]:
    """The default limit and where it comes from (for messages); None: unknown."""
    if LIMIT_VARIABLE in environ:
        return parse_limit_mb(environ[LIMIT_VARIABLE], LIMIT_VARIABLE), f"{LIMIT_VARIABLE}"
    known = [b for b in (available_bytes(), cgroup_headroom_bytes()) if b is not None]
    if not known:
        return None, "no limit: the available memory is unknown"
    available = min(known)
    return int(AVAILABLE_FRACTION * available), \
        f"{AVAILABLE_FRACTION:g} of the {available / MB:.0f} MB available"


def check_memory(scene: Scene, limit_bytes: int | None = None, first_period: int = 0) -> MemoryEstimate:
    """Refuse (ResourceError) a scene whose estimated memory exceeds the
    limit: ``limit_bytes``, else :func:`memory_limit_bytes`; ``first_period``
    as for :func:`estimate_memory`. Returns the estimate."""
    estimate = estimate_memory(scene, first_period)
    if limit_bytes is None:
        limit_bytes, source = memory_limit_bytes()
        if limit_bytes is None:
            return estimate
    else:
        source = "the limit given"
    if estimate.total_bytes > limit_bytes:
        raise ResourceError(
            f"scene needs about {estimate.total_bytes / MB:.6g} MB of memory, more than the limit of "
            f"{limit_bytes / MB:.6g} MB ({source}; set {LIMIT_VARIABLE} or --memory-limit-mb to "
            f"change it). Largest parts: {largest_parts(estimate)}")
    return estimate


def largest_parts(estimate: MemoryEstimate, count: int = 3) -> str:
    """The ``count`` largest recordings of an estimate, each with the parameters that size it."""
    largest = sorted(estimate.by_recording().items(), key=lambda item: -item[1])[:count]
    return "; ".join(f"{name} {nbytes / MB:.6g} MB ({estimate.sized_by[name]})"
                     for name, nbytes in largest if nbytes > 0)
