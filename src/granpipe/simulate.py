"""Scene -> kernel -> Dataset.

:func:`simulate` validates a scene, lays out the kernel's arrays, runs the
chosen integrator in chunks of periods (with a progress bar on long runs)
and turns the recordings into one xarray Dataset (variables in
:mod:`granpipe.datasets`), the kernel's final state included, from which
another run can continue (:mod:`granpipe.restart`). A run that faults
(overlap beyond the limit, order violated, non-finite state, full buffer)
raises :class:`SimulationError` and returns nothing.

The scene is derived once per run (:func:`granpipe.physics.derive`, carried in
:class:`KernelRun`). A new recording is one entry per layer: its flag (a
field of ``kernels.chain.Flags``, its bit in ``read_flags`` and
``layout.F_*``, its value in :func:`flags_from_scene`), its buffer (a field
of ``layout.Recordings``, sized in :func:`empty_recordings`), the kernels'
calls, and its variables (one ``_*_variables`` function here, registered in
:mod:`granpipe.datasets`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from granpipe import interrupts, physics, restart
from granpipe.variables import Contents, make_contents
from granpipe.kernels import layout as L
from granpipe.kernels.chain import Flags
from granpipe.kernels.event import LEAST_PROGRESS_PERIODS, run_event
from granpipe.kernels.verlet import run_verlet
from granpipe.progress import Progress as _Progress
from granpipe.resources import trajectory_capacity
from granpipe.restart import final_state_digest  # noqa: F401  (part of this module's API)
from granpipe.scene import Scene


class SimulationError(RuntimeError):
    """The run hit a numerical fault; no result is written."""


@dataclass(frozen=True)
class KernelRun:
    """One run's kernel input and output (layouts in :mod:`granpipe.kernels.layout`):
    the scene derived once, the flags, the params array, the state the kernel
    advances and the buffers it records into; a continued run's origin (the
    run it continues: its final state, as stored, and the period it ended at)."""

    derived: physics.Derived
    flags: Flags
    params: np.ndarray
    state: L.KernelState
    recordings: L.Recordings
    origin: restart.Origin | None = None

    @property
    def first_period(self) -> int:
        """Index of the run's first period: 0, or where the run it continues ended."""
        return 0 if self.origin is None else self.origin.period

    @property
    def x(self) -> np.ndarray:
        """Grain positions [m] at the end of the run."""
        return self.state.x

    @property
    def v(self) -> np.ndarray:
        """Grain velocities [m/s] at the end of the run."""
        return self.state.v

    @property
    def cs(self) -> np.ndarray:
        """Contact states at the end of the run (state.contacts)."""
        return self.state.contacts


def flags_from_scene(scene: Scene, derived: physics.Derived) -> Flags:
    """The kernel's switches: an effect that cannot act, or a recording not asked for, is off."""
    e, o = scene.effects, scene.observables
    return Flags(dissipation=e.dissipation and scene.contact.eta_sep < 1.0,
                 wall_motion=e.wall_motion and derived.amplitude_m > 0.0,
                 gravity=e.gravity, energy=o.energy, impacts=o.impacts, episodes=o.episodes,
                 trajectory=o.trajectory)


def flag_bits(flags: Flags) -> int:
    """The flags as the kernels take them: bit i is field i (layout.F_*)."""
    return sum(1 << i for i, on in enumerate(flags) if on)


RUNNERS = {"verlet": run_verlet, "event": run_event}
"""integration.integrator -> kernel(flags, params, state, recordings, period_from, period_to)."""


def kernel_params(scene: Scene, d: physics.Derived, first_period: int = 0) -> np.ndarray:
    """The params array; times are absolute, so a run starting at ``first_period``
    records from, and ends, that many periods later than the scene says."""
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
    p[L.P_RECORD_FROM] = (first_period + scene.integration.transient_periods) * d.period_s
    p[L.P_CONTACT_STEPS] = scene.integration.contact_steps
    p[L.P_END_TIME] = run_duration_s(scene, first_period)
    p[L.P_CLOSED_FORM] = 1.0 if scene.integration.closed_form_pairs else 0.0
    p[L.P_SWITCH] = L.SWITCH_RAMP if scene.contact.switch == "ramp" else L.SWITCH_HYSTERESIS
    p[L.P_SWITCH_WIDTH] = scene.contact.switch_width_m_s
    p[L.P_STALL_MOVES] = stall_moves(scene.grains.N)
    return p


STALL_MOVES_PER_CONTACT = 64
"""The event integrator's progress guard: how many moves (flights, steps, events) in a
row may leave its time unchanged, per contact, before it stops with NO_PROGRESS.

Legitimate such moves are events that fall on one instant, taken one after
another (a contact that starts where another ends, a flight's contact reached
while a cluster steps). Measured on main with the guard forced lower (300
periods each: N = 2, 5, 8, 10; Gamma 0 to 40; phi 0.5 to 0.99; gravity
pressing the chain on a wall; ramp, sign switch, hysteresis; integrated pairs;
a trajectory): never more than 2 in a row. 64 per contact (384 at N = 5) is a
margin of over 100, and costs nothing: a stalled kernel reaches it within
microseconds."""


def stall_moves(n_grains: int) -> int:
    """Moves in a row without progress in time before the event integrator stops."""
    return STALL_MOVES_PER_CONTACT * (n_grains + 1)


def run_duration_s(scene: Scene, first_period: int = 0) -> float:
    """When the run ends [s]: integration.duration_s or periods / f after the
    start of ``first_period``."""
    integ = scene.integration
    if integ.duration_s is not None:
        return first_period / scene.drive.frequency_Hz + integ.duration_s
    return (first_period + integ.periods) / scene.drive.frequency_Hz


def simulated_periods(scene: Scene) -> int:
    """Periods the kernel enters: all of them, or those up to integration.duration_s."""
    return min(scene.integration.periods,
               math.ceil(run_duration_s(scene) * scene.drive.frequency_Hz - 1e-9))


def trajectory_windows_s(scene: Scene, d: physics.Derived, first_period: int = 0) -> np.ndarray:
    """[start, end) times [s] of the trajectory windows, counted from ``first_period``."""
    period = d.period_s
    return np.array([[(first_period + a) * period, (first_period + b) * period]
                     for a, b in scene.observables.trajectory_windows]).reshape(-1, 2)


def _schedule_first_sample(state: L.KernelState, windows: np.ndarray) -> None:
    state.scalars[L.KS_NEXT_SAMPLE] = windows[0, 0] if len(windows) else math.inf
    state.counters[L.SC_WINDOW] = 0


def initial_state(scene: Scene, params: np.ndarray, windows: np.ndarray) -> L.KernelState:
    """The kernel state at t = 0: the scene's initial positions and velocities, all contacts open."""
    n = scene.grains.N
    x = np.array(physics.initial_positions_m(scene), dtype=float)
    v = np.zeros(n) if scene.initial.velocities_m_s is None else np.array(scene.initial.velocities_m_s, float)
    scalars = np.zeros(L.NKS)
    scalars[L.KS_KINETIC] = 0.5 * params[L.P_MASS] * float(v @ v)
    state = L.KernelState(x=x, v=v, a=np.full(n, params[L.P_GRAVITY]), contacts=np.zeros((n + 1, L.NCS)),
                          detectors=np.zeros((2, L.NPS)), scalars=scalars,
                          counters=np.zeros(L.NSC, dtype=np.int64))
    _schedule_first_sample(state, windows)
    return state


def continued_state(scene: Scene, origin: restart.Origin, params: np.ndarray, flags: Flags,
                    windows: np.ndarray) -> L.KernelState:
    """The kernel state a continued run starts from: a copy of the parent's final
    state, with this run's trajectory windows scheduled, and Verlet's last forces
    evaluated again where the drive or eta_sep changed (:mod:`granpipe.restart`)."""
    state = L.KernelState(*(np.array(part, copy=True) for part in origin.state))
    _schedule_first_sample(state, windows)
    parent = origin.scene
    changed = (parent.drive != scene.drive or parent.contact.eta_sep != scene.contact.eta_sep)
    if scene.integration.integrator == "verlet" and changed:
        before = physics.derive(parent)
        restart.reevaluate_verlet_boundary(state, kernel_params(parent, before, origin.period),
                                           flags_from_scene(parent, before), params, flags)
    return state


def empty_recordings(scene: Scene, flags: Flags, windows: np.ndarray, first_period: int = 0) -> L.Recordings:
    """Buffers for what the scene records, sized from its observables (empty where off).

    The kernels index the per-period records by the absolute period, so a
    continued run's rows start at ``first_period``; np.zeros leaves the rows
    before it, which nothing writes, unbacked by physical memory where they are
    large (calloc)."""
    o = scene.observables
    recorded_periods = scene.integration.periods - scene.integration.transient_periods
    n = scene.grains.N
    return L.Recordings(
        per_period=np.zeros((first_period + scene.integration.periods, L.NPA)),
        episodes=np.zeros((o.episodes_per_period * recorded_periods if flags.episodes else 0, L.NEP)),
        peaks=np.zeros((o.impacts_per_period * recorded_periods if flags.impacts else 0, L.NPK)),
        trajectory=np.zeros((trajectory_capacity(scene) if flags.trajectory else 0, L.trajectory_columns(n))),
        windows=windows, counts=np.zeros(L.NRC, dtype=np.int64), fault=np.zeros(L.NFT))


def allocate(scene: Scene, derived: physics.Derived, origin: restart.Origin | None = None) -> KernelRun:
    """Kernel arrays for the initial state of a scene, or for its continuation from ``origin``."""
    first = 0 if origin is None else origin.period
    params = kernel_params(scene, derived, first)
    flags = flags_from_scene(scene, derived)
    windows = trajectory_windows_s(scene, derived, first)
    state = (initial_state(scene, params, windows) if origin is None
             else continued_state(scene, origin, params, flags, windows))
    return KernelRun(derived=derived, flags=flags, params=params, state=state,
                     recordings=empty_recordings(scene, flags, windows, first), origin=origin)


_FAULTS = {
    L.EPISODES_FULL: "the episode buffer is full ({value:.0f} episodes); raise observables.episodes_per_period",
    L.IMPACTS_FULL: "the impact buffer is full ({value:.0f} impacts); raise observables.impacts_per_period",
    L.TRAJECTORY_FULL: "the trajectory buffer is full ({value:.0f} samples); raise observables.trajectory_capacity",
    L.OVERLAP_TOO_LARGE: "the overlap of grains {i0} and {i1} reached {value:.4g} m",
    L.OUTSIDE_TUBE: "grain {g} entered the {side} wall by {value:.4g} m",
    L.ORDER_VIOLATED: "grains {i0} and {i1} passed through each other (overlap {value:.4g} m > d)",
    L.NOT_FINITE: "grain {g} has a non-finite position or velocity ({value})",
    L.NO_PROGRESS: "the event integrator made no progress in simulated time in period {index}: {value:.0f} "
                   "moves in a row left its time unchanged (or advanced it by less than "
                   f"{LEAST_PROGRESS_PERIODS:g} of a period each; a kernel bug: please report the scene)",
}


def fault_message(run: KernelRun, status: int) -> str:
    n = run.state.x.shape[0]
    rec = run.recordings
    index = int(rec.counts[L.RC_FAULT_INDEX])
    grain = index if status == L.NOT_FINITE else (0 if index == 0 else n - 1)
    what = _FAULTS[status].format(value=rec.fault[L.FT_VALUE], index=index, i0=index - 1, i1=index, g=grain,
                                  side="left" if index == 0 else "right")
    if status in (L.OVERLAP_TOO_LARGE, L.OUTSIDE_TUBE):
        what += _deep_overlap_advice(run, status)
    d = run.derived
    return (f"simulation of N = {n}, phi = {d.phi:g}, Gamma = {d.Gamma:g}, f = {d.frequency_Hz:g} Hz stopped "
            f"at t = {rec.fault[L.FT_TIME]:.9g} s: {what}")


def _deep_overlap_advice(run: KernelRun, status: int) -> str:
    """What an overlap beyond the limit says, and what to change. Both integrators
    resolve a collision (the event integrator by its contact steps, Verlet by
    physics.check_resolvable): the overlap is the collision's own, not an
    integration error (a scene of benchmarks/scan_scenes.py peaked at 5.039% of d
    at 16 and 64 contact steps and with Verlet at 1e-8 s). The speed at which a
    free collision presses as deep says how hard the chain was driven."""
    d = run.derived
    diameter = 2.0 * d.radius_m
    overlap = run.recordings.fault[L.FT_VALUE]
    stiffness, reduced_mass = d.collision_constants("wall" if status == L.OUTSIDE_TUBE else "grain")
    speed = physics.impact_speed_for_overlap_m_s(stiffness, reduced_mass, overlap)
    return (f" ({overlap / diameter:.3g} d), beyond integration.max_overlap_fraction = "
            f"{run.params[L.P_OVERLAP_LIMIT] / diameter:.3g}: a free collision goes that deep at {speed:.3g} m/s "
            f"(this drive's impacts were expected below {d.fastest_impact_m_s:.3g} m/s). The overlap is the "
            "collision's own, not an integration error: raise integration.max_overlap_fraction (below 0.5) to "
            "accept it, or drive the chain less hard")


def run_kernel(scene: Scene, progress: bool | None = None,
               origin: restart.Origin | None = None) -> tuple[KernelRun, float]:
    """Run a scene's integrator over all periods (from ``origin``, if given);
    return its arrays and wall time [s]."""
    derived = physics.derive(scene)
    physics.check_resolvable(scene, derived)
    run = allocate(scene, derived, origin)
    kernel = RUNNERS[scene.integration.integrator]
    bits = flag_bits(run.flags)
    periods = simulated_periods(scene)
    offset = run.first_period
    bar = _Progress(periods, progress)
    start = time.perf_counter()
    try:
        done, chunk = 0, 1
        while done < periods:
            first, last = offset + done, offset + min(periods, done + chunk)
            called = time.perf_counter()
            before = _snapshot(run)
            status = kernel(bits, run.params, run.state, run.recordings, first, last)
            while status in BUFFER_FULL:
                # a full buffer costs a retry of this chunk, never the run: runs are
                # deterministic, so the retry is the run a larger buffer would have made;
                # past the memory limit the retry counts what it cannot keep instead
                run = _with_grown_buffer(run, status)
                _restore(run, before, first, last)
                status = kernel(bits, run.params, run.state, run.recordings, first, last)
            if status != L.OK:
                raise SimulationError(fault_message(run, status))
            chunk = next_chunk_periods(last - first, time.perf_counter() - called)
            done = last - offset
            bar.update(done)
            interrupts.check()
    finally:
        bar.close()
    return run, time.perf_counter() - start


BUFFER_FULL = {L.EPISODES_FULL: "episodes", L.IMPACTS_FULL: "peaks", L.TRAJECTORY_FULL: "trajectory"}
"""Fault statuses of a full recording buffer, and the Recordings field each names."""


def _snapshot(run: KernelRun) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """What a kernel call changes besides the rows it appends: the state, the counts, the fault record."""
    return [np.copy(part) for part in run.state], np.copy(run.recordings.counts), np.copy(run.recordings.fault)


def _restore(run: KernelRun, snapshot: tuple[list[np.ndarray], np.ndarray, np.ndarray],
             first: int, last: int) -> None:
    """Undo a kernel call over periods [first, last) (rows past the saved counts are
    overwritten), keeping the decision to drop what a full buffer cannot keep."""
    state, counts, fault = snapshot
    for part, saved in zip(run.state, state):
        np.copyto(part, saved)
    drop = run.recordings.counts[L.RC_DROP_WHEN_FULL]
    run.recordings.counts[:] = counts
    run.recordings.counts[L.RC_DROP_WHEN_FULL] = drop
    run.recordings.per_period[first:last] = 0.0   # accumulated into; zero before the call
    run.recordings.fault[:] = fault


def _with_grown_buffer(run: KernelRun, status: int) -> KernelRun:
    """``run`` with the full buffer doubled, within the memory limit (granpipe.resources);
    at the limit, the same run set to count what full buffers cannot keep."""
    from granpipe.resources import memory_limit_bytes

    field = BUFFER_FULL[status]
    full = getattr(run.recordings, field)
    grown = np.zeros((2 * max(full.shape[0], 1), full.shape[1]))
    in_use = sum(a.nbytes for a in run.recordings if isinstance(a, np.ndarray))
    limit, _ = memory_limit_bytes()
    if status == L.TRAJECTORY_FULL:   # sized exactly before the run (trajectory_capacity): a bug if full
        raise SimulationError(fault_message(run, status))
    if limit is not None and in_use + grown.nbytes - full.nbytes > limit:
        run.recordings.counts[L.RC_DROP_WHEN_FULL] = 1
        return run
    grown[:full.shape[0]] = full
    return KernelRun(derived=run.derived, flags=run.flags, params=run.params, state=run.state,
                     recordings=run.recordings._replace(**{field: grown}), origin=run.origin)


CHUNK_S = 0.2
"""How long one kernel call should last [s]. Python runs its signal handlers
(the CLI's SIGTERM and SIGINT, granpipe.interrupts) only between calls, so this bounds
how long an interrupt waits, as long as one period takes less
(tests/test_nothing_lost.py). Chunks do not change results: a run continued
at a period boundary is the run that never stopped (tests/test_kernel_state.py)."""


def next_chunk_periods(last_periods: int, last_s: float) -> int:
    """Periods for the next kernel call: what fits CHUNK_S at the last call's
    rate, at most twice the last call's (the first call, 1 period, may include
    compilation), and at least one."""
    if last_s <= 0.0:
        return 2 * last_periods
    return max(1, min(2 * last_periods, int(last_periods * CHUNK_S / last_s)))


def simulate(scene: Scene, progress: bool | None = None, continue_from: xr.Dataset | None = None) -> xr.Dataset:
    """Simulate a scene; the Dataset holds every requested recording and the final state.

    ``continue_from``: a run Dataset (from this function, or read back with
    :func:`granpipe.datasets.open_dataset`) to continue from its final state,
    at the period boundary where it ended, P0 (its ``final_period``). The
    continued run's ``period`` coordinate is P0 .. P0 + periods - 1, and its
    ``time`` coordinate and every recorded time are absolute; but
    ``integration.periods``, ``.transient_periods``, ``.duration_s`` and
    ``observables.trajectory_windows`` count periods from its own start, as do
    the windows of :func:`granpipe.analysis.summarize_run` on the result (they
    index its periods by position). What the scene may change is
    :mod:`granpipe.restart`'s table, refused by name (ContinuationError, a
    SceneError) before any work. The result records the origin: attributes
    ``continued_from_period`` and ``continued_from_digest`` (the parent's
    :func:`final_state_digest`), and its start state as ``start_*``.
    """
    return simulate_contents(scene, progress, continue_from).to_dataset()


def simulate_contents(scene: Scene, progress: bool | None = None,
                      continue_from: xr.Dataset | Contents | None = None) -> Contents:
    """:func:`simulate`'s run as :class:`granpipe.variables.Contents`, for a job that
    summarises and stores it without needing its Dataset (granpipe.batch)."""
    origin = None if continue_from is None else restart.origin(continue_from, scene)
    run, wall_s = run_kernel(scene, progress, origin)
    return run_contents(scene, run, wall_s)


def _per_period(run: KernelRun) -> np.ndarray:
    """The per-period records of the run's own periods."""
    return run.recordings.per_period[run.first_period:]


def _energy_variables(run: KernelRun) -> dict[str, np.ndarray]:
    per = _per_period(run)
    duration = np.where(per[:, L.PA_DURATION] > 0, per[:, L.PA_DURATION], np.nan)
    data = {"energy_start": per[:, L.PA_ENERGY_START],
            "kinetic_energy": per[:, L.PA_KINETIC_INT] / duration,
            "elastic_energy": per[:, L.PA_ELASTIC_INT] / duration,
            "wall_work": per[:, [L.PA_WORK_LEFT, L.PA_WORK_RIGHT]],
            "dissipated_energy": per[:, L.PA_DISSIPATED]}
    if run.flags.gravity:
        data["gravity_work"] = per[:, L.PA_GRAVITY_WORK]
    return data


_EPISODE_COLUMNS = (("episode_start", L.EP_START), ("episode_end", L.EP_END),
                    ("episode_peak_force", L.EP_PEAK_FORCE), ("episode_peak_time", L.EP_PEAK_TIME),
                    ("episode_entry_speed", L.EP_ENTRY_SPEED), ("episode_exit_speed", L.EP_EXIT_SPEED),
                    ("episode_max_overlap", L.EP_MAX_OVERLAP))


def _episode_variables(run: KernelRun) -> dict[str, np.ndarray]:
    ep = run.recordings.episodes[: run.recordings.counts[L.RC_EPISODES]]
    data = {"episode_contact": ep[:, L.EP_CONTACT].astype(np.int32)}
    for name, col in _EPISODE_COLUMNS:
        data[name] = ep[:, col]
    return data


def _impact_variables(scene: Scene, run: KernelRun) -> dict[str, np.ndarray]:
    periods = scene.integration.periods
    pk = run.recordings.peaks[: run.recordings.counts[L.RC_PEAKS]]
    # the kernels emit peaks in detection order, which may differ by wall: sort by time
    pk = pk[np.argsort(pk[:, L.PK_TIME], kind="stable")]
    wall = pk[:, L.PK_WALL].astype(np.int32)
    t = pk[:, L.PK_TIME]
    cycles = t / run.derived.period_s
    period_index = np.floor(cycles).astype(np.int64)
    # A continued run's first peak may lie just before its start (detected after
    # it): it belongs to the run continued from, which never saw it detected.
    own = period_index >= run.first_period
    return {"impact_wall": wall[own], "impact_time": t[own], "impact_force": pk[own, L.PK_FORCE],
            **impact_records(wall[own], t[own], pk[own, L.PK_FORCE], run.derived.period_s, run.first_period,
                             periods, scene.integration.transient_periods)}


def impact_records(wall: np.ndarray, t: np.ndarray, force: np.ndarray, period_s: float, first_period: int,
                   periods: int, transient_periods: int) -> dict[str, np.ndarray]:
    """What the impacts (wall, time [s], force [N], in time order) say per impact
    and per period: the impact's period and phase, and per period and wall the
    impact count (-1 in the transient) and the largest impact's force and phase.
    One formula for the run and for a batch file, which stores only the impacts
    and makes these again, bit for bit (granpipe.batchfile)."""
    cycles = t / period_s
    period_index = np.floor(cycles).astype(np.int64)
    phase = cycles - period_index
    row = period_index - first_period
    # one bin per (period, wall); np.add.at gave the same counts 20 times slower
    count = np.bincount(row * 2 + wall, minlength=2 * periods).reshape(periods, 2).astype(np.int32)
    largest_force, largest_phase = _largest_per_period(row, wall, force, phase, periods)
    recorded = np.arange(periods) >= transient_periods
    count_f = np.where(recorded[:, None], count, -1)
    return {"impact_period": period_index, "impact_phase": phase,
            "impact_count": count_f.astype(np.int32), "largest_impact_phase": largest_phase,
            "largest_impact_force": largest_force}


def _largest_per_period(row: np.ndarray, wall: np.ndarray, force: np.ndarray, phase: np.ndarray,
                        periods: int) -> tuple[np.ndarray, np.ndarray]:
    """Per period (``row``) and wall the largest impact's force [N] and phase, NaN
    where there is none; of equal forces the later impact's. Impacts in time order
    fill each wall's periods one after the other, so each period's largest is one
    reduction over its run of impacts: a stable sort by force, written so that the
    largest lands last, gave the same values at 6 times the cost (0.48 ms for a
    run's 5,700 impacts; tests/test_contents.py checks the two agree)."""
    if not np.isfinite(force).all():
        raise ValueError("impact forces must be finite")
    largest_force, largest_phase = np.full((periods, 2), np.nan), np.full((periods, 2), np.nan)
    for w in (0, 1):
        at = np.flatnonzero(wall == w)
        if at.size == 0:
            continue
        r, f = row[at], force[at]
        if (r[1:] < r[:-1]).any():
            raise ValueError("impacts must be in time order")
        starts = np.flatnonzero(np.concatenate(([True], r[1:] != r[:-1])))
        top = np.maximum.reduceat(f, starts)
        is_top = f == np.repeat(top, np.diff(np.append(starts, at.size)))
        last_top = np.maximum.reduceat(np.where(is_top, np.arange(at.size), -1), starts)
        largest_force[r[starts], w] = top
        largest_phase[r[starts], w] = phase[at[last_top]]
    return largest_force, largest_phase


def _trajectory_variables(run: KernelRun) -> dict[str, np.ndarray]:
    tr = run.recordings.trajectory[: run.recordings.counts[L.RC_SAMPLES]]
    n = run.state.x.shape[0]
    return {"x": tr[:, 1:1 + n], "v": tr[:, 1 + n:1 + 2 * n], "wall_position": tr[:, 1 + 2 * n:3 + 2 * n],
            "wall_force": tr[:, 3 + 2 * n:5 + 2 * n]}


def _state_variables(scene: Scene, run: KernelRun) -> dict[str, np.ndarray]:
    """The final state (every run) and, for a continued run, the start state as stored."""
    data = restart.state_variables(run.state, run.first_period + scene.integration.periods, "final")
    if run.origin is not None:
        data.update(restart.state_variables(run.origin.state, run.origin.period, "start"))
    return data


def _origin_attrs(run: KernelRun) -> dict[str, object]:
    if run.origin is None:
        return {}
    return {"continued_from_period": run.origin.period, "continued_from_digest": run.origin.digest,
            "continued_from_scene": run.origin.scene.to_json()}


def to_dataset(scene: Scene, run: KernelRun, wall_s: float) -> xr.Dataset:
    """The Dataset of a kernel run (what :func:`simulate` returns)."""
    return run_contents(scene, run, wall_s).to_dataset()


def run_contents(scene: Scene, run: KernelRun, wall_s: float) -> Contents:
    n = scene.grains.N
    o = scene.observables
    d = run.derived
    rec = run.recordings
    first = run.first_period
    data: dict[str, np.ndarray] = {}
    coords: dict[str, np.ndarray] = {
        "grain": np.arange(n), "wall": np.array(["left", "right"]),
        "period": np.arange(first, first + scene.integration.periods), "contact": np.arange(n + 1)}
    if o.energy:
        data.update(_energy_variables(run))
    if o.episodes:
        data.update(_episode_variables(run))
        coords["episode"] = np.arange(rec.counts[L.RC_EPISODES])
    if o.impacts:
        data.update(_impact_variables(scene, run))
        coords["impact"] = np.arange(len(data["impact_time"]))
    if o.trajectory:
        data.update(_trajectory_variables(run))
        coords["time"] = rec.trajectory[: rec.counts[L.RC_SAMPLES], 0]
    data.update(_state_variables(scene, run))
    start_counters = np.zeros(L.NSC, dtype=np.int64) if run.origin is None else run.origin.state.counters
    attrs = {
        "title": "granpipe simulation of a vibrated granular chain",
        "scene": scene.to_json(),
        "integrator": scene.integration.integrator,
        "Gamma": d.Gamma, "phi": d.phi, "N": n, "f": d.frequency_Hz,
        "wall_clock_s": wall_s,
        "kernel_steps": int(run.state.counters[L.SC_STEP] - start_counters[L.SC_STEP]),
        "kernel_events": int(run.state.counters[L.SC_EVENTS] - start_counters[L.SC_EVENTS]),
        "eta_sep_kinetic_energy_restitution": scene.contact.eta_sep,
        "velocity_restitution": physics.velocity_restitution(scene.contact.eta_sep),
        "impact_rule": (f"a wall-force peak counts as an impact when the force falls below "
                        f"{o.peak_drop_ratio:g} times it on both sides"),
        **d.as_attrs(),
        **_origin_attrs(run),
    }
    if o.impacts:
        attrs["impact_count_note"] = "-1 marks transient periods, in which impacts were not recorded"
    attrs.update(_not_kept_attrs(rec))
    return make_contents(data, coords, attrs)


def _not_kept_attrs(rec: L.Recordings) -> dict[str, object]:
    """How many episodes and impacts a full buffer could not keep once the memory limit was
    reached, and the time of the first (granpipe.kernels.recorders.dropped); none: no attribute."""
    attrs: dict[str, object] = {}
    for kind, count, first in (("episodes", L.RC_EPISODES_DROPPED, L.FT_FIRST_EPISODE_DROPPED),
                               ("impacts", L.RC_PEAKS_DROPPED, L.FT_FIRST_PEAK_DROPPED)):
        if rec.counts[count]:
            attrs[f"{kind}_not_kept"] = int(rec.counts[count])
            attrs[f"{kind}_not_kept_from_s"] = float(rec.fault[first])
            attrs[f"{kind}_not_kept_reason"] = "the buffer was full and growing it would pass the memory limit"
    return attrs
