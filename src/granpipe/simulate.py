"""Scene -> kernel -> Dataset.

:func:`simulate` validates a scene, lays out the kernel's arrays, runs the
chosen integrator in chunks of periods (with a progress bar on long runs)
and turns the recordings into one xarray Dataset (variables in
:mod:`granpipe.datasets`). A run that faults (overlap beyond the limit, order
violated, non-finite state, full buffer) raises :class:`SimulationError` and
returns nothing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
import xarray as xr

from granpipe import physics
from granpipe.datasets import make_dataset
from granpipe.kernels import layout as L
from granpipe.progress import Progress as _Progress
from granpipe.scene import Scene


class SimulationError(RuntimeError):
    """The run hit a numerical fault; no result is written."""


@dataclass
class KernelArrays:
    """Everything a kernel reads and updates; see :mod:`granpipe.kernels.layout`."""

    params: np.ndarray
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    cs: np.ndarray
    ks: np.ndarray
    per: np.ndarray
    episodes: np.ndarray
    ps: np.ndarray
    peaks: np.ndarray
    windows: np.ndarray
    traj: np.ndarray
    cnt: np.ndarray
    ft: np.ndarray


@dataclass(frozen=True)
class Flags:
    """Compile-time switches of a kernel, chosen from the scene."""

    dissipation: bool
    wall_motion: bool
    gravity: bool
    energy: bool
    impacts: bool
    episodes: bool
    trajectory: bool

    @classmethod
    def from_scene(cls, scene: Scene) -> "Flags":
        e, o = scene.effects, scene.observables
        return cls(dissipation=e.dissipation and scene.contact.eta_sep < 1.0,
                   wall_motion=e.wall_motion and physics.derive(scene).amplitude_m > 0.0,
                   gravity=e.gravity, energy=o.energy, impacts=o.impacts, episodes=o.episodes,
                   trajectory=o.trajectory)

    def astuple(self) -> tuple[bool, ...]:
        return (self.dissipation, self.wall_motion, self.gravity, self.energy, self.impacts,
                self.episodes, self.trajectory)


def _verlet_runner(flags: Flags, arr: KernelArrays, period_from: int, period_to: int) -> int:
    from granpipe.kernels.verlet import run_verlet

    return run_verlet(*flags.astuple(), arr.params, arr.x, arr.v, arr.a, arr.cs, arr.ks, arr.per,
                      period_from, period_to, arr.episodes, arr.ps, arr.peaks, arr.windows,
                      arr.traj, arr.cnt, arr.ft)


def _event_runner(flags: Flags, arr: KernelArrays, period_from: int, period_to: int) -> int:
    from granpipe.kernels.event import run_event

    return run_event(*flags.astuple(), arr.params, arr.x, arr.v, arr.a, arr.cs, arr.ks, arr.per,
                     period_from, period_to, arr.episodes, arr.ps, arr.peaks, arr.windows,
                     arr.traj, arr.cnt, arr.ft)


RUNNERS: dict[str, Callable[[Flags, KernelArrays, int, int], int]] = {
    "verlet": _verlet_runner,
    "event": _event_runner,
}


def kernel_params(scene: Scene) -> np.ndarray:
    d = physics.derive(scene)
    p = np.zeros(L.NPARAM)
    p[L.P_MASS] = d.mass_kg
    p[L.P_RADIUS] = d.radius_m
    p[L.P_K_GRAIN] = d.k_grain
    p[L.P_K_WALL] = d.k_wall
    p[L.P_ETA_SEP] = scene.contact.eta_sep
    p[L.P_RELOAD_SPEED] = scene.contact.reload_speed_m_s
    p[L.P_AMPLITUDE] = d.amplitude_m
    p[L.P_OMEGA] = d.omega_rad_s
    p[L.P_X_LEFT0] = 0.0
    p[L.P_X_RIGHT0] = d.length_m
    p[L.P_DT] = scene.integration.dt_s
    p[L.P_GRAVITY] = scene.effects.gravity_m_s2 if scene.effects.gravity else 0.0
    p[L.P_OVERLAP_LIMIT] = scene.integration.max_overlap_fraction * scene.grains.diameter_m
    p[L.P_FREQUENCY] = d.frequency_Hz
    p[L.P_DROP_RATIO] = scene.observables.peak_drop_ratio
    p[L.P_TRAJ_INTERVAL] = scene.observables.trajectory_interval_s
    p[L.P_RECORD_FROM] = scene.integration.transient_periods * d.period_s
    p[L.P_CONTACT_STEPS] = scene.integration.contact_steps
    p[L.P_END_TIME] = run_duration_s(scene)
    p[L.P_CLOSED_FORM] = 1.0 if scene.integration.closed_form_pairs else 0.0
    p[L.P_SWITCH] = L.SWITCH_RAMP if scene.contact.switch == "ramp" else L.SWITCH_HYSTERESIS
    p[L.P_SWITCH_WIDTH] = scene.contact.switch_width_m_s
    return p


def run_duration_s(scene: Scene) -> float:
    integ = scene.integration
    if integ.duration_s is not None:
        return integ.duration_s
    return integ.periods / scene.drive.frequency_Hz


def simulated_periods(scene: Scene) -> int:
    """Periods the kernel enters: all of them, or those up to integration.duration_s."""
    return min(scene.integration.periods,
               math.ceil(run_duration_s(scene) * scene.drive.frequency_Hz - 1e-9))


def trajectory_capacity(scene: Scene) -> int:
    o = scene.observables
    period = 1.0 / scene.drive.frequency_Hz
    expected = sum((b - a) * period / o.trajectory_interval_s + 2 for a, b in o.trajectory_windows)
    if expected > o.trajectory_capacity:
        from granpipe.scene import SceneError

        raise SceneError(
            f"observables.trajectory_interval_s = {o.trajectory_interval_s!r}: the windows need "
            f"{expected:.0f} samples, more than observables.trajectory_capacity = {o.trajectory_capacity}")
    return int(expected) + 1


def allocate(scene: Scene) -> KernelArrays:
    """Kernel arrays for the initial state of a scene."""
    n = scene.grains.N
    o = scene.observables
    params = kernel_params(scene)
    recorded_periods = scene.integration.periods - scene.integration.transient_periods
    x = np.array(physics.initial_positions_m(scene), dtype=float)
    v = np.zeros(n) if scene.initial.velocities_m_s is None else np.array(scene.initial.velocities_m_s, float)
    a = np.full(n, params[L.P_GRAVITY])
    ks = np.zeros(L.NKS)
    ks[L.KS_KINETIC] = 0.5 * params[L.P_MASS] * float(v @ v)
    period = 1.0 / scene.drive.frequency_Hz
    windows = np.array([[a_ * period, b_ * period] for a_, b_ in o.trajectory_windows]).reshape(-1, 2)
    ks[L.KS_NEXT_SAMPLE] = windows[0, 0] if len(windows) else math.inf
    return KernelArrays(
        params=params, x=x, v=v, a=a,
        cs=np.zeros((n + 1, L.NCS)), ks=ks,
        per=np.zeros((scene.integration.periods, L.NPA)),
        episodes=np.zeros((o.episodes_per_period * recorded_periods if o.episodes else 0, L.NEP)),
        ps=np.zeros((2, L.NPS)),
        peaks=np.zeros((o.impacts_per_period * recorded_periods if o.impacts else 0, L.NPK)),
        windows=windows,
        traj=np.zeros((trajectory_capacity(scene) if o.trajectory else 0, L.trajectory_columns(n))),
        cnt=np.zeros(L.NCN, dtype=np.int64), ft=np.zeros(L.NFT),
    )


_FAULTS = {
    L.EPISODES_FULL: "the episode buffer is full ({value:.0f} episodes); raise observables.episodes_per_period",
    L.IMPACTS_FULL: "the impact buffer is full ({value:.0f} impacts); raise observables.impacts_per_period",
    L.TRAJECTORY_FULL: "the trajectory buffer is full ({value:.0f} samples); raise observables.trajectory_capacity",
    L.OVERLAP_TOO_LARGE: "the overlap of grains {i0} and {i1} reached {value:.4g} m, beyond "
                         "integration.max_overlap_fraction of d; reduce the step or check the scene",
    L.OUTSIDE_TUBE: "grain {g} entered the {side} wall by {value:.4g} m, beyond integration.max_overlap_fraction "
                    "of d; reduce the step or check the scene",
    L.ORDER_VIOLATED: "grains {i0} and {i1} passed through each other (overlap {value:.4g} m > d)",
    L.NOT_FINITE: "grain {g} has a non-finite position or velocity ({value})",
}


def fault_message(arr: KernelArrays, status: int) -> str:
    n = arr.x.shape[0]
    index = int(arr.cnt[L.CN_FAULT_INDEX])
    grain = index if status == L.NOT_FINITE else (0 if index == 0 else n - 1)
    what = _FAULTS[status].format(value=arr.ft[L.FT_VALUE], i0=index - 1, i1=index, g=grain,
                                  side="left" if index == 0 else "right")
    return f"simulation stopped at t = {arr.ft[L.FT_TIME]:.9g} s: {what}"


def run_kernel(scene: Scene, progress: bool | None = None) -> tuple[KernelArrays, float]:
    """Run a scene's integrator over all periods; return its arrays and wall time [s]."""
    physics.check_resolvable(scene)
    arr = allocate(scene)
    flags = Flags.from_scene(scene)
    runner = RUNNERS[scene.integration.integrator]
    periods = simulated_periods(scene)
    chunk = max(1, periods // 100)
    bar = _Progress(periods, progress)
    start = time.perf_counter()
    try:
        for first in range(0, periods, chunk):
            last = min(periods, first + chunk)
            status = runner(flags, arr, first, last)
            if status != L.OK:
                raise SimulationError(fault_message(arr, status))
            bar.update(last)
    finally:
        bar.close()
    return arr, time.perf_counter() - start


def simulate(scene: Scene, progress: bool | None = None) -> xr.Dataset:
    """Simulate a scene; the Dataset holds every requested recording."""
    arr, wall_s = run_kernel(scene, progress)
    return to_dataset(scene, arr, wall_s)


def to_dataset(scene: Scene, arr: KernelArrays, wall_s: float) -> xr.Dataset:
    n = scene.grains.N
    o = scene.observables
    d = physics.derive(scene)
    period_s = d.period_s
    periods = scene.integration.periods
    data: dict[str, np.ndarray] = {}
    coords: dict[str, np.ndarray] = {
        "grain": np.arange(n), "wall": np.array(["left", "right"]), "period": np.arange(periods)}
    if o.energy:
        per = arr.per
        duration = np.where(per[:, L.PA_DURATION] > 0, per[:, L.PA_DURATION], np.nan)
        data["energy_start"] = per[:, L.PA_ENERGY_START]
        data["kinetic_energy"] = per[:, L.PA_KINETIC_INT] / duration
        data["elastic_energy"] = per[:, L.PA_ELASTIC_INT] / duration
        data["wall_work"] = per[:, [L.PA_WORK_LEFT, L.PA_WORK_RIGHT]]
        data["dissipated_energy"] = per[:, L.PA_DISSIPATED]
    if o.episodes:
        ep = arr.episodes[: arr.cnt[L.CN_EPISODES]]
        coords["episode"] = np.arange(len(ep))
        data["episode_contact"] = ep[:, L.EP_CONTACT].astype(np.int32)
        for name, col in (("episode_start", L.EP_START), ("episode_end", L.EP_END),
                          ("episode_peak_force", L.EP_PEAK_FORCE), ("episode_peak_time", L.EP_PEAK_TIME),
                          ("episode_entry_speed", L.EP_ENTRY_SPEED), ("episode_exit_speed", L.EP_EXIT_SPEED),
                          ("episode_max_overlap", L.EP_MAX_OVERLAP)):
            data[name] = ep[:, col]
    if o.impacts:
        pk = arr.peaks[: arr.cnt[L.CN_PEAKS]]
        # the kernels emit peaks in detection order, which may differ by wall: sort by time
        pk = pk[np.argsort(pk[:, L.PK_TIME], kind="stable")]
        coords["impact"] = np.arange(len(pk))
        wall = pk[:, L.PK_WALL].astype(np.int32)
        t = pk[:, L.PK_TIME]
        cycles = t / period_s
        period_index = np.floor(cycles).astype(np.int64)
        phase = cycles - period_index
        data.update(impact_wall=wall, impact_time=t, impact_force=pk[:, L.PK_FORCE],
                    impact_period=period_index, impact_phase=phase)
        count = np.zeros((periods, 2), dtype=np.int32)
        np.add.at(count, (period_index, wall), 1)
        largest_force = np.full((periods, 2), np.nan)
        largest_phase = np.full((periods, 2), np.nan)
        order = np.argsort(pk[:, L.PK_FORCE], kind="stable")  # ascending: the largest is written last
        largest_force[period_index[order], wall[order]] = pk[order, L.PK_FORCE]
        largest_phase[period_index[order], wall[order]] = phase[order]
        recorded = np.arange(periods) >= scene.integration.transient_periods
        count_f = np.where(recorded[:, None], count, -1)
        data.update(impact_count=count_f.astype(np.int32), largest_impact_phase=largest_phase,
                    largest_impact_force=largest_force)
    if o.trajectory:
        tr = arr.traj[: arr.cnt[L.CN_SAMPLES]]
        coords["time"] = tr[:, 0]
        data["x"] = tr[:, 1:1 + n]
        data["v"] = tr[:, 1 + n:1 + 2 * n]
        data["wall_position"] = tr[:, 1 + 2 * n:3 + 2 * n]
        data["wall_force"] = tr[:, 3 + 2 * n:5 + 2 * n]
    attrs = {
        "title": "granpipe simulation of a vibrated granular chain",
        "scene": scene.to_json(),
        "integrator": scene.integration.integrator,
        "Gamma": d.Gamma, "phi": d.phi, "N": n, "f": d.frequency_Hz,
        "wall_clock_s": wall_s,
        "kernel_steps": int(arr.cnt[L.CN_STEP]),
        "kernel_events": int(arr.cnt[L.CN_EVENTS]),
        "eta_sep_kinetic_energy_restitution": scene.contact.eta_sep,
        "velocity_restitution": physics.velocity_restitution(scene.contact.eta_sep),
        "impact_rule": (f"a wall-force peak counts as an impact when the force falls below "
                        f"{o.peak_drop_ratio:g} times it on both sides"),
        **d.as_attrs(),
    }
    if o.impacts:
        attrs["impact_count_note"] = "-1 marks transient periods, in which impacts were not recorded"
    return make_dataset(data, coords, attrs)
