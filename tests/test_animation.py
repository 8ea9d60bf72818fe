"""Animations (issue 15): the files hold the frames asked for, a rendered
frame shows the grains where the run's x puts them, contacts take the colour
of their force, bad options are refused by name, and an interrupted render
leaves nothing behind.

One short run (N = 5, Gamma = 20, 30 periods, trajectory over periods 28-30,
whose grains are spread out) serves every test; clips are 1 period at 10 fps.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb

from granpipe import animation
from granpipe.cli import main
from granpipe.datasets import write_netcdf
from granpipe.scene import Scene
from granpipe.simulate import simulate

WINDOW = (28, 29)


@pytest.fixture(scope="module")
def run():
    scene = Scene.from_dict({"drive": {"Gamma": 20}, "integration": {"periods": 30},
                             "observables": {"trajectory_windows": [[28, 30]]}})
    return simulate(scene)


@pytest.fixture(scope="module")
def run_file(run, tmp_path_factory):
    return write_netcdf(run, tmp_path_factory.mktemp("run") / "run.nc")


def _rgb(colour: str) -> np.ndarray:
    return np.array(to_rgb(colour)) * 255


def _pixel(frames: animation.ChainFrames, image: np.ndarray, x_m: float, y_m: float = 0.0) -> np.ndarray:
    """RGB at the data point (x_m, y_m) of the tube axes; display y runs up, rows down."""
    col, y_display = frames.tube_axes.transData.transform((x_m, y_m))
    return image[image.shape[0] - 1 - int(round(y_display)), int(round(col)), :3].astype(float)


def test_mp4_has_the_frames_and_size_asked_for(run, tmp_path):
    import imageio_ffmpeg

    path = animation.animate(run, tmp_path / "chain.mp4", window=WINDOW, fps=10, size=(320, 240))
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8) for f in reader]
    assert meta["size"] == (320, 240)
    assert meta["fps"] == pytest.approx(10)
    assert len(frames) == 10  # 1 period at 1 period per second, 10 fps
    assert all(f.size == 320 * 240 * 3 for f in frames)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left


def test_gif_has_the_frames_size_and_duration_asked_for(run, tmp_path):
    from PIL import Image

    path = animation.animate(run, tmp_path / "chain.gif", window=(28, 30), speed=2.0, fps=15, size=(320, 240))
    with Image.open(path) as gif:
        assert gif.size == (320, 240)
        assert gif.n_frames == 15  # 2 periods at 2 periods per second, 15 fps
        delays = []
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(gif.info["duration"])
    assert sum(delays) == pytest.approx(1000, abs=10)  # the clip lasts n / fps seconds


def test_first_frame_shows_the_grains_where_x_says(run):
    plan = animation.plan_frames(run, WINDOW, speed=1.0, fps=10)
    frames = animation.ChainFrames(run, plan, (960, 540))
    image = frames.render(0).copy()
    t = run["time"].values
    sample = int(np.argmin(np.abs(t - plan.times_s[0])))
    assert t[sample] == pytest.approx(plan.times_s[0], abs=1e-12)  # frame 0 is a sample: no interpolation
    x = run["x"].values[sample]
    d = 5.0e-3
    grain, background = _rgb(animation.GRAIN_COLOUR), _rgb(animation.BACKGROUND)
    for xi in x:
        for offset in (0.0, -0.4 * d, 0.4 * d):  # inside the disc of diameter d
            np.testing.assert_allclose(_pixel(frames, image, xi + offset), grain, atol=3)
        np.testing.assert_allclose(_pixel(frames, image, xi, 0.4 * d), grain, atol=3)
    gaps = [(a, b) for a, b, force in zip(x, x[1:], frames.force_N[0, 1:-1]) if b - a > 1.3 * d and force == 0]
    assert gaps, "the test run should have spread-out grains at frame 0"
    for a, b in gaps:
        np.testing.assert_allclose(_pixel(frames, image, 0.5 * (a + b)), background, atol=3)
        np.testing.assert_allclose(_pixel(frames, image, a + 0.6 * d), background, atol=3)  # the disc ends at d/2


def test_a_later_frame_shows_the_grains_moved(run):
    plan = animation.plan_frames(run, WINDOW, speed=1.0, fps=10)
    frames = animation.ChainFrames(run, plan, (960, 540))
    k = 5
    image = frames.render(k).copy()
    x = np.array([np.interp(plan.times_s[k], run["time"].values, run["x"].values[:, i]) for i in range(5)])
    assert np.abs(x - frames.x_m[0]).max() > 2.5e-3, "grains should have moved by half a diameter"
    for xi in x:
        np.testing.assert_allclose(_pixel(frames, image, xi), _rgb(animation.GRAIN_COLOUR), atol=3)


def test_contacts_take_the_colour_of_their_force(run):
    plan = animation.plan_frames(run, (28, 30), speed=1.0, fps=30)
    frames = animation.ChainFrames(run, plan, (960, 540))
    k, contact = np.unravel_index(np.argmax(frames.force_N), frames.force_N.shape)
    image = frames.render(k).copy()
    force = frames.force_N[k, contact]
    assert force == pytest.approx(frames.force_norm.vmax)  # the window's largest: the colour bar's top
    expected = np.array(frames._cmap.to_rgba(force)[:3]) * 255
    np.testing.assert_allclose(_pixel(frames, image, frames.contact_points_m(k)[contact]), expected, atol=3)


def test_grain_contact_force_is_the_hertz_loading_force(run):
    scene = Scene.from_dict({"drive": {"Gamma": 20}})
    ds = run.isel(time=slice(0, 3)).copy()
    x = np.array([[0.0025, 0.0074, 0.02, 0.03, 0.04]] * 3)
    ds["x"] = (("time", "grain"), x)
    forces = animation.contact_forces_N(ds, scene)
    from granpipe import physics
    k_n = physics.derive(scene).k_grain
    np.testing.assert_allclose(forces[0, 1:-1], [k_n * 1.0e-4**1.5, 0.0, 0.0, 0.0], rtol=1e-12)
    np.testing.assert_array_equal(forces[:, 0], ds["wall_force"].values[:, 0])


@pytest.mark.parametrize("options, named", [
    ({"window": (20, 29)}, "window"),
    ({"window": (29, 28)}, "window"),
    ({"window": (28, 31)}, "window"),
    ({"fps": 0}, "fps"),
    ({"fps": 500}, "fps"),
    ({"speed": -1}, "speed"),
    ({"speed": 1000}, "frames"),
    ({"size": (321, 240)}, "size"),
    ({"size": (100000, 240)}, "size"),
])
def test_bad_options_are_refused_by_name(run, tmp_path, options, named):
    with pytest.raises(animation.AnimationError, match=named):
        animation.animate(run, tmp_path / "chain.mp4", **options)
    assert list(tmp_path.iterdir()) == []


def test_gif_refuses_a_frame_rate_it_cannot_hold(run, tmp_path):
    with pytest.raises(animation.AnimationError, match="fps = 60"):
        animation.animate(run, tmp_path / "chain.gif", window=WINDOW, fps=60)


def test_a_run_without_trajectory_says_how_to_record_one(tmp_path):
    ds = simulate(Scene.from_dict({"integration": {"periods": 2}}))
    with pytest.raises(animation.AnimationError, match="--trajectory"):
        animation.animate(ds, tmp_path / "chain.mp4")


@pytest.mark.parametrize("args, named", [
    (["--fps", "abc"], "fps = 'abc'"),
    (["--window", "28"], "window = '28'"),
    (["--window", "10:20"], "--trajectory 10:20"),
    (["--size", "big"], "size = 'big'"),
    (["--size", "1e400x160"], "size = (inf, 160)"),
    (["-o", "folder.gif"], "is a folder or not a file"),
    (["-o", "chain.avi"], "unknown extension"),
    (["-o", "run.nc/chain.mp4"], "cannot write"),
])
def test_cli_refuses_bad_options_with_status_2(run_file, tmp_path, monkeypatch, capsys, args, named):
    monkeypatch.chdir(run_file.parent)
    if "folder.gif" in args:
        (tmp_path / "folder.gif").mkdir()
        args = ["-o", str(tmp_path / "folder.gif")]
    out = ["-o", str(tmp_path / "chain.mp4")] if "-o" not in args else []
    assert main(["animate", str(run_file), *out, *args]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
    assert sorted(p.name for p in run_file.parent.iterdir()) == ["run.nc"]
    assert [p.name for p in tmp_path.iterdir()] == (["folder.gif"] if "folder.gif" in str(args) else [])


def test_cli_writes_the_animation(run_file, tmp_path, capsys):
    out = tmp_path / "clip" / "chain.gif"
    assert main(["animate", str(run_file), "-o", str(out), "--window", "28:29", "--fps", "5",
                 "--size", "320x240"]) == 0
    assert out.exists() and f"wrote {out}" in capsys.readouterr().out


def _start_animate(args: list[str], cwd: Path) -> tuple[subprocess.Popen, list[bytes]]:
    proc = subprocess.Popen([sys.executable, "-m", "granpipe.cli", "animate", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    err: list[bytes] = []
    threading.Thread(target=lambda: err.extend(iter(lambda: proc.stderr.read1(256), b"")), daemon=True).start()
    return proc, err


def _wait_for(condition, proc: subprocess.Popen, what: str, timeout_s: float = 60) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"granpipe animate ended ({proc.returncode}) or timed out before {what}")
        time.sleep(0.005)


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGINT, id="SIGINT"),
                                 pytest.param(signal.SIGTERM, id="SIGTERM")])
def test_interrupted_render_leaves_nothing(run_file, tmp_path, sig):
    """Killed mid-render, once the progress bar shows (3 s in): a clip of
    2 periods at 0.01 periods per second and 60 fps would take minutes."""
    out = tmp_path / "clips"
    out.mkdir()
    proc, err = _start_animate([str(run_file), "-o", str(out / "chain.mp4"), "--speed", "0.01", "--fps", "60",
                                "--progress"], tmp_path)
    _wait_for(lambda: b"frames" in b"".join(err), proc, "the progress bar")
    assert any(out.iterdir()), "the temporary file should exist while rendering"
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == 128 + sig
    assert list(out.iterdir()) == []
    assert b"no output written" in b"".join(err)
