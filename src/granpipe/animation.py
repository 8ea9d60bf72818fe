"""Animations of a run's trajectory window: the chain in its vibrating tube,
contacts coloured by force, the two wall forces underneath.

* :func:`plan_frames` checks the window, speed and frame rate against the run
  and gives each frame its time;
* :class:`ChainFrames` lays out one figure for a plan and renders any frame
  to an RGBA array (no I/O; the tests read its pixels);
* :func:`animate` checks every option, renders each frame and writes MP4
  (ffmpeg, the binary of the imageio-ffmpeg wheel) or GIF (Pillow), atomically.

What a frame shows, at frame time t (the run's samples interpolated
linearly in time):

* grains as discs of the run's diameter d at x, walls (surfaces at
  ``wall_position``) as blocks, the tube bore drawn at +-0.6 d; equal aspect,
  metres on the axis;
* each contact (left wall, grain pairs, right wall) as a bar at its contact
  point, coloured by the largest force it had in the samples since the
  previous frame (at least one sample interval back), so that a collision of
  ~1e-3 T shows whenever a sample caught it. Wall contacts take the recorded
  ``wall_force``; grain pairs the Hertz force k_n delta^(3/2) of their overlap
  delta = d - (x_(i+1) - x_i), the loading curve, which exceeds the true force
  by at most 1 / eta_sep while a contact separates. A contact with no force
  is not drawn. The colour bar is in newtons, from 0 to the window's largest;
* the time in periods t / T and the drive phase (t f) mod 1; the title holds
  N, phi, Gamma, f and the state of the frame's period (n and mode), from
  :func:`granpipe.run_states.summarize` (:func:`granpipe.analysis.summarize_run`
  over its default windows, named in the title);
* the force on each wall over the whole window, with a cursor at t.

Frames are drawn by blitting: the static parts (axes, colour bar, force
traces) are drawn once, and each frame restores them and draws the artists
that move.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np
import xarray as xr

from granpipe import interrupts, physics, run_states
from granpipe.analysis.summary import scene_of
from granpipe.counts import MAX_FRAMES, frame_count
from granpipe.progress import Progress
from granpipe.scene import Scene
from granpipe.tempfiles import atomic, replaceable

SPEED_RANGE_PERIODS_PER_S = (1.0e-3, 1.0e3)
"""Allowed speeds: drive periods per second of video (default 1)."""
FPS_RANGE = (1.0, 120.0)
GIF_MAX_FPS = 50.0
"""A GIF stores frame delays in whole 1/100 s, and players stretch delays
under 2/100 s to 1/10 s."""
SIZE_RANGE_PX = (160, 3840)
"""Allowed width and height [pixels]; both even, as H.264's 4:2:0 colour needs."""
GIF_MAX_BYTES = 1_000_000_000
"""Pillow holds every GIF frame (one byte a pixel) until it writes the file."""
DEFAULT_SIZE_PX = (960, 540)
"""Also the size the layout is drawn for at 100 dpi; other sizes scale the
dpi, so that text keeps its share of the frame."""
MIN_FRAMES = 2

GRAIN_COLOUR = "#3b75af"
WALL_COLOUR = "#555555"
TUBE_COLOUR = "#999999"
BACKGROUND = "white"
FORCE_CMAP = "YlOrRd"
BORE_HALF_HEIGHT_D = 0.6
"""Half the drawn bore, in grain diameters: the tube lines clear the discs."""


class AnimationError(ValueError):
    """An option or the run cannot make an animation; the message names the
    option and its allowed range, or says what the run lacks."""


def _trajectory_hint(first: float = 995, last: float = 1000) -> str:
    return (f"record one with `granpipe simulate ... --trajectory {first:g}:{last:g}` (periods FIRST:LAST), "
            f"or observables.trajectory_windows in the scene")


def recorded_windows(ds: xr.Dataset) -> list[tuple[float, float]]:
    """The run's stretches of trajectory samples, as [first, last] periods:
    samples further apart than 1.5 sampling intervals start a new stretch."""
    if "x" not in ds or ds.sizes.get("time", 0) < 2:
        raise AnimationError(f"the run has no trajectory window (x, v, wall_position, wall_force on "
                             f"'time'); {_trajectory_hint()}")
    scene = scene_of(ds)
    period_s = 1.0 / scene.drive.frequency_Hz
    t = ds["time"].values
    breaks = np.flatnonzero(np.diff(t) > 1.5 * scene.observables.trajectory_interval_s)
    firsts = np.concatenate(([0], breaks + 1))
    lasts = np.concatenate((breaks, [len(t) - 1]))
    return [(t[a] / period_s, t[b] / period_s) for a, b in zip(firsts, lasts) if b > a]


@dataclass(frozen=True)
class FramePlan:
    """When each frame is: ``times_s`` (frame,) [s] from the window's start."""

    window_periods: tuple[float, float]
    speed_periods_per_s: float
    fps: float
    times_s: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.times_s)


def _check_range(name: str, value, low: float, high: float, what: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not low <= number <= high:
        raise AnimationError(f"{name} = {value!r}: must be a number in [{low:g}, {high:g}] {what}")
    return number


def _check_window(ds: xr.Dataset, window) -> tuple[float, float]:
    stretches = recorded_windows(ds)
    if window is None:
        return stretches[-1]
    try:
        if isinstance(window, str):
            raise ValueError(window)
        first, last = (float(w) for w in window)
    except (TypeError, ValueError):
        raise AnimationError(f"window = {window!r}: must be FIRST:LAST, two periods, e.g. 995:1000") from None
    recorded = ", ".join(f"[{a:g}, {b:g}]" for a, b in stretches)
    slack = 1e-9 * max(abs(first), abs(last), 1.0)  # sample times are sums of float steps
    if not (math.isfinite(first) and math.isfinite(last) and first < last):
        raise AnimationError(f"window = {window!r}: needs first < last, in periods (recorded: {recorded})")
    if not any(a - slack <= first and last <= b + slack for a, b in stretches):
        raise AnimationError(f"window = ({first:g}, {last:g}) periods: outside the recorded trajectory "
                             f"(recorded: {recorded} periods); {_trajectory_hint(first, last)}")
    return first, last


def plan_frames(ds: xr.Dataset, window=None, speed: float = 1.0, fps: float = 30.0) -> FramePlan:
    """Frame times of an animation of ``window`` ([first, last] periods, the
    run's last recorded stretch if None) at ``speed`` drive periods per
    second of video and ``fps`` frames per second; refuses, naming the
    option, a window outside the recorded samples, a speed or fps out of
    range, or fewer than :data:`MIN_FRAMES` frames."""
    first, last = _check_window(ds, window)
    speed = _check_range("speed", speed, *SPEED_RANGE_PERIODS_PER_S, "drive periods per second of video")
    fps = _check_range("fps", fps, *FPS_RANGE, "frames per second")
    n_frames = frame_count(first, last, speed, fps)
    if n_frames > MAX_FRAMES:
        raise AnimationError(f"window ({first:g}, {last:g}) at speed = {speed:g} periods/s and fps = {fps:g} "
                             f"gives {n_frames} frames, more than {MAX_FRAMES} (a shorter window, a higher "
                             f"speed or a lower fps)")
    if n_frames < MIN_FRAMES:
        raise AnimationError(f"window ({first:g}, {last:g}) at speed = {speed:g} periods/s and fps = {fps:g} "
                             f"gives {n_frames} frames; at least {MIN_FRAMES} are needed (a longer window, "
                             f"a lower speed or a higher fps)")
    period_s = 1.0 / scene_of(ds).drive.frequency_Hz
    times = (first + np.arange(n_frames) * speed / fps) * period_s
    return FramePlan((first, last), speed, fps, times)


def check_size(size) -> tuple[int, int]:
    """(width, height) [pixels], each even and in :data:`SIZE_RANGE_PX`."""
    low, high = SIZE_RANGE_PX
    try:
        width, height = (int(s) for s in size)
        ok = (all(low <= s <= high and s % 2 == 0 for s in (width, height))
              and tuple(size) == (width, height) and not isinstance(size, str))
    except (TypeError, ValueError, OverflowError):   # OverflowError: an infinite size
        ok = False
    if not ok:
        raise AnimationError(f"size = {size!r}: must be WIDTH x HEIGHT pixels, each an even integer "
                             f"in [{low}, {high}]")
    return width, height


def contact_forces_N(ds: xr.Dataset, scene: Scene) -> np.ndarray:
    """Force of each contact at each sample (time, contact) [N]; contacts as
    the episodes number them: 0 left wall, i = 1..N-1 grains i-1 and i, N
    right wall. Grain pairs: the loading force k_n delta^(3/2)."""
    derived = physics.derive(scene)
    x = ds["x"].values
    overlap = np.maximum(0.0, scene.grains.diameter_m - np.diff(x, axis=1))
    wall_force = ds["wall_force"].values
    return np.column_stack([wall_force[:, 0], derived.k_grain * overlap**1.5, wall_force[:, 1]])


def _frame_peaks(times_s: np.ndarray, sample_times_s: np.ndarray, forces: np.ndarray,
                 frame_step_s: float, sample_step_s: float) -> np.ndarray:
    """(frame, contact): the largest force in the samples of (t - back, t],
    back = max(frame step, sample step) so that every frame sees a sample."""
    back = max(frame_step_s, sample_step_s) * (1 + 1e-9)
    lo = np.searchsorted(sample_times_s, times_s - back, side="right")
    hi = np.maximum(np.searchsorted(sample_times_s, times_s, side="right"), lo + 1)
    return np.array([forces[a:b].max(axis=0) for a, b in zip(lo, np.minimum(hi, len(forces)))])


def _interpolate(times_s: np.ndarray, sample_times_s: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(times_s, sample_times_s, column) for column in values.T])


def _state_title(ds: xr.Dataset) -> tuple[Callable[[int], str], str]:
    """A function from period to the state's label, and a caption saying
    where the states come from (or why there are none)."""
    try:
        summary = run_states.summarize(ds)
    except run_states.RunStatesError as err:
        return (lambda period: "n and mode not analysed"), f"no states: {err}"
    rows = run_states.state_rows(summary)
    w0, w1 = summary.attrs["analysis_window"]

    def label(period: int) -> str:
        row = run_states.state_at(rows, period)
        return f"{row.label()}, state of periods [{row.start}, {row.end})"

    return label, f"states by granpipe.analysis.summarize_run, window [{w0}, {w1}) periods"


class ChainFrames:
    """One figure for a plan; :meth:`render` draws frame k into it and
    returns the canvas as an (height, width, 4) RGBA uint8 array (a view of
    the canvas buffer, valid until the next render)."""

    def __init__(self, ds: xr.Dataset, plan: FramePlan, size_px=DEFAULT_SIZE_PX):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.plan = plan
        self.scene = scene = scene_of(ds)
        self.size_px = width, height = check_size(size_px)
        self.period_s = 1.0 / scene.drive.frequency_Hz
        t = ds["time"].values
        forces = contact_forces_N(ds, scene)
        frame_step = plan.speed_periods_per_s / plan.fps * self.period_s
        self.x_m = _interpolate(plan.times_s, t, ds["x"].values)
        self.wall_m = _interpolate(plan.times_s, t, ds["wall_position"].values)
        self.force_N = _frame_peaks(plan.times_s, t, forces, frame_step, scene.observables.trajectory_interval_s)
        self._state_label, self._state_caption = _state_title(ds)

        dpi = 100.0 * min(width / DEFAULT_SIZE_PX[0], height / DEFAULT_SIZE_PX[1])
        # Agg truncates the canvas size to whole pixels: keep it off W - 1e-13
        self.figure = Figure(figsize=((width + 1e-6) / dpi, (height + 1e-6) / dpi), dpi=dpi,
                             facecolor=BACKGROUND)
        self.canvas = FigureCanvasAgg(self.figure)
        if self.canvas.get_width_height() != (width, height):
            raise RuntimeError(f"canvas of {self.canvas.get_width_height()} pixels, not {self.size_px}")
        in_window = (t >= plan.times_s[0]) & (t <= plan.window_periods[1] * self.period_s)
        self._build(ds, t, in_window, forces)
        self.canvas.draw()
        self._background = self.canvas.copy_from_bbox(self.figure.bbox)

    @property
    def n_frames(self) -> int:
        return self.plan.n_frames

    def _build(self, ds: xr.Dataset, t: np.ndarray, in_window: np.ndarray, forces: np.ndarray) -> None:
        from matplotlib.cm import ScalarMappable
        from matplotlib.collections import EllipseCollection
        from matplotlib.colors import Normalize
        from matplotlib.patches import Rectangle

        d = self.scene.grains.diameter_m
        n = self.scene.grains.N
        fig = self.figure
        self.tube_axes = ax = fig.add_axes((0.08, 0.52, 0.80, 0.32))
        walls = ds["wall_position"].values[in_window]
        ax.set_xlim(walls[:, 0].min() - 1.5 * d, walls[:, 1].max() + 1.5 * d)
        ax.set_ylim(-0.9 * d, 0.9 * d)
        ax.set_aspect("equal", adjustable="box")
        ax.apply_aspect()  # the box shrinks to equal aspect; the colour bar takes its height
        box = ax.get_position()
        ax.set_yticks([])
        ax.set_xlabel("x [m]")
        bore = BORE_HALF_HEIGHT_D * d
        for y in (-bore, bore):
            ax.axhline(y, color=TUBE_COLOUR, lw=1.0)

        dynamic = []
        self._grains = EllipseCollection(np.full(n, d), np.full(n, d), np.zeros(n), units="xy",
                                         offsets=np.zeros((n, 2)), offset_transform=ax.transData,
                                         facecolors=GRAIN_COLOUR, edgecolors="none", zorder=2)
        self._walls = [Rectangle((0.0, -bore), d, 2 * bore, facecolor=WALL_COLOUR, zorder=3)
                       for _ in range(2)]
        self.force_norm = Normalize(0.0, max(float(forces[in_window].max(initial=0.0)), 1e-9))
        self._cmap = ScalarMappable(self.force_norm, FORCE_CMAP)
        self._contacts = EllipseCollection(np.full(n + 1, 0.2 * d), np.full(n + 1, 0.8 * d), np.zeros(n + 1),
                                           units="xy", offsets=np.zeros((n + 1, 2)),
                                           offset_transform=ax.transData, edgecolors="none", zorder=4)
        ax.add_collection(self._grains)
        ax.add_collection(self._contacts)
        for wall in self._walls:
            ax.add_patch(wall)
        dynamic += [self._grains, *self._walls, self._contacts]

        cax = fig.add_axes((box.x1 + 0.02, box.y0, 0.015, box.height))
        fig.colorbar(self._cmap, cax=cax, label="contact force [N]")

        fax = fig.add_axes((0.08, 0.10, 0.80, 0.30))
        periods = t[in_window] / self.period_s
        fax.plot(periods, ds["wall_force"].values[in_window, 0], color="#1b9e77", label="left wall")
        fax.plot(periods, ds["wall_force"].values[in_window, 1], color="#d95f02", label="right wall")
        fax.set_xlim(*self.plan.window_periods)
        fax.set_xlabel("t / T (drive periods)")
        fax.set_ylabel("wall force [N]")
        fax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncols=2, borderaxespad=0.2)
        self._cursor = fax.axvline(self.plan.window_periods[0], color="black", lw=1.0)

        derived = physics.derive(self.scene)
        heading = (f"N = {n}, φ = {derived.phi:g}, Γ = {derived.Gamma:g}, f = {derived.frequency_Hz:g} Hz, "
                   f"d = {d * 1e3:g} mm")
        fig.text(0.5, 0.985, heading, ha="center", va="top", fontsize=10)
        self._title = fig.text(0.5, 0.935, "", ha="center", va="top", fontsize=10, weight="bold")
        fig.text(0.5, 0.89, self._state_caption, ha="center", va="top", fontsize=7, color="#444444")
        self._clock = ax.text(0.0, 1.04, "", transform=ax.transAxes, ha="left", va="bottom", fontsize=9,
                              family="monospace")
        dynamic += [self._cursor, self._clock]
        for artist in dynamic:
            artist.set_animated(True)
        self._dynamic = dynamic

    def contact_points_m(self, k: int) -> np.ndarray:
        """x of each contact point at frame k [m]: the wall surfaces and the
        midpoints between neighbouring grains."""
        x = self.x_m[k]
        return np.concatenate(([self.wall_m[k, 0]], 0.5 * (x[1:] + x[:-1]), [self.wall_m[k, 1]]))

    def _update(self, k: int) -> None:
        d = self.scene.grains.diameter_m
        x = self.x_m[k]
        self._grains.set_offsets(np.column_stack([x, np.zeros_like(x)]))
        self._walls[0].set_x(self.wall_m[k, 0] - d)
        self._walls[1].set_x(self.wall_m[k, 1])
        force = self.force_N[k]
        colours = self._cmap.to_rgba(force)
        colours[force <= 0.0, 3] = 0.0
        points = self.contact_points_m(k)
        self._contacts.set_offsets(np.column_stack([points, np.zeros_like(points)]))
        self._contacts.set_facecolors(colours)
        cycles = self.plan.times_s[k] / self.period_s
        self._cursor.set_xdata([cycles, cycles])
        self._clock.set_text(f"t = {cycles:9.3f} T   drive phase {cycles % 1.0:.3f}")
        title = self._state_label(int(math.floor(cycles + 1e-9)))
        if title != self._title.get_text():
            # the title changes only where the state does: it belongs to the
            # background, which is redrawn then (text costs half a frame)
            self._title.set_text(title)
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.figure.bbox)

    def render(self, k: int) -> np.ndarray:
        self._update(k)
        self.canvas.restore_region(self._background)
        for artist in self._dynamic:
            self.figure.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())

    def frames(self) -> Iterator[np.ndarray]:
        for k in range(self.n_frames):
            yield self.render(k)


def _write_mp4(path: Path, frames: Iterable[np.ndarray], fps: float, size_px: tuple[int, int]) -> None:
    import imageio_ffmpeg

    # the temporary name ends in .tmp, so the container is named, not guessed
    writer = imageio_ffmpeg.write_frames(str(path), size_px, pix_fmt_in="rgba", fps=fps, codec="libx264",
                                         macro_block_size=2, ffmpeg_log_level="error",
                                         output_params=["-f", "mp4"])
    writer.send(None)
    try:
        for frame in frames:
            writer.send(frame)
    except BaseException:
        # imageio-ffmpeg kills ffmpeg on an interrupt; a plain close() would
        # wait for it to finish a file that is about to be removed
        try:
            writer.throw(KeyboardInterrupt)
        except KeyboardInterrupt:
            pass
        raise
    writer.close()


def _write_gif(path: Path, frames: Iterable[np.ndarray], fps: float, size_px: tuple[int, int]) -> None:
    from PIL import Image

    # fast octree: 7 ms a 960x540 frame against 48 for median cut, and the
    # frames have a few flat colours
    images = [Image.fromarray(frame[..., :3]).quantize(256, method=Image.Quantize.FASTOCTREE,
                                                       dither=Image.Dither.NONE)
              for frame in frames]
    # delays are whole 1/100 s: alternate them (30 fps: 30, 40, 30 ms) so
    # that the clip lasts its n / fps seconds
    ticks = np.round(np.arange(len(images) + 1) * 100.0 / fps)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=[int(10 * t) for t in np.diff(ticks)], loop=0)


WRITERS: dict[str, Callable[[Path, Iterable[np.ndarray], float, tuple[int, int]], None]] = {
    ".mp4": _write_mp4,
    ".gif": _write_gif,
}


def check_output(path: Path, plan: FramePlan, size_px: tuple[int, int]) -> None:
    """Refuse an output that is a folder or not a file (the rename would replace
    a device), whose extension has no writer, and a GIF at a frame rate or of
    a size that GIF or Pillow cannot hold."""
    if not replaceable(path):
        raise AnimationError(f"output = {str(path)!r}: is a folder or not a file; give a file's path")
    suffix = path.suffix.lower()
    if suffix not in WRITERS:
        raise AnimationError(f"output = {str(path)!r}: unknown extension {path.suffix!r}; "
                             f"use {' or '.join(sorted(WRITERS))}")
    if suffix == ".gif":
        if plan.fps > GIF_MAX_FPS:
            raise AnimationError(f"fps = {plan.fps:g}: a GIF plays at most {GIF_MAX_FPS:g} frames per second "
                                 f"(frame delays are whole 1/100 s); use .mp4 or fps <= {GIF_MAX_FPS:g}")
        need = plan.n_frames * size_px[0] * size_px[1]
        if need > GIF_MAX_BYTES:
            raise AnimationError(f"a GIF of {plan.n_frames} frames of {size_px[0]}x{size_px[1]} pixels needs "
                                 f"{need / 1e9:.1f} GB to encode, more than {GIF_MAX_BYTES / 1e9:g} GB; "
                                 f"use .mp4, or a shorter window, a lower fps or a smaller size")


@contextmanager
def _atomic_output(path: Path) -> Iterator[Path]:
    """granpipe.tempfiles.atomic, with the temporary file created at once, so
    that an unwritable output is refused before any rendering."""
    with atomic(path) as tmp:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp.touch(exist_ok=False)
        except OSError as err:  # nothing was created
            raise AnimationError(f"output = {str(path)!r}: cannot write there ({err.filename}: "
                                 f"{err.strerror or err})") from None
        yield tmp


def animate(ds: xr.Dataset, output, window=None, speed: float = 1.0, fps: float = 30.0,
            size=DEFAULT_SIZE_PX, progress: bool | None = None) -> Path:
    """Render a run's trajectory window to ``output`` (.mp4 or .gif) and return its path.

    ``window``: [first, last] periods inside one recorded stretch (default:
    the last one); ``speed``: drive periods per second of video; ``fps``:
    frames per second; ``size``: (width, height) pixels. Every option is
    checked, and the output's folder made writable, before any frame is
    drawn; the file appears only once complete. ``progress``: a bar on
    stderr (default: when stderr is a terminal).
    """
    output = Path(output)
    plan = plan_frames(ds, window, speed, fps)
    size_px = check_size(size)
    check_output(output, plan, size_px)
    write = WRITERS[output.suffix.lower()]
    with _atomic_output(output) as tmp:
        chain = ChainFrames(ds, plan, size_px)
        bar = Progress(plan.n_frames, progress, unit="frames")

        def frames() -> Iterator[np.ndarray]:
            for k, frame in enumerate(chain.frames()):
                interrupts.check()   # a Ctrl-C that matplotlib swallowed
                yield frame
                bar.update(k + 1)

        try:
            write(tmp, frames(), plan.fps, size_px)
        finally:
            bar.close()
    return output
