"""Writing a result where there is no room (issue 21): a full file system, or a
file-size limit (``ulimit -f``; SIGXFSZ ignored, so write() fails with EFBIG as
it fails with ENOSPC on a full disk). The error names the file, no partial
file is left, and the next run with room writes it. The workflow's rules write
through the same writer (tests/test_workflow.py runs one under the limit)."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from granpipe import animation, batchfile
from granpipe.datasets import open_dataset, write_netcdf
from granpipe.report import write_text
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.tempfiles import WriteError, atomic

LIMIT_BYTES = 20_000


def _limited():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT_BYTES, resource.RLIM_INFINITY))


def _simulate(out, limited: bool) -> subprocess.CompletedProcess:
    # 100 periods with episodes: a file of ~60 kB
    return subprocess.run([sys.executable, "-m", "granpipe.cli", "simulate", "--periods", "100",
                           "--no-progress", "-o", str(out)], capture_output=True, text=True, timeout=600,
                          preexec_fn=_limited if limited else None)


def test_cli_simulate_past_a_file_size_limit(tmp_path):
    out = tmp_path / "run.nc"
    proc = _simulate(out, limited=True)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith(f"granpipe: error: {out}: cannot be written"), proc.stderr
    assert f"a file-size limit of {LIMIT_BYTES} bytes (ulimit -f)" in proc.stderr and "no output written" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []
    proc = _simulate(out, limited=False)
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > LIMIT_BYTES and open_dataset(out).sizes["period"] == 100


def _write_in_child(what: str, path) -> subprocess.CompletedProcess:
    code = ("import sys, numpy as np, xarray as xr\n"
            "from granpipe.datasets import write_netcdf\nfrom granpipe.report import write_text\n"
            f"path = {str(path)!r}\n"
            "if sys.argv[1] == 'netcdf':\n"
            "    write_netcdf(xr.Dataset({'noise': ('x', np.random.default_rng(0).random(20000))}), path)\n"
            "else:\n"
            "    write_text(path, 'x' * 50000)\n")
    return subprocess.run([sys.executable, "-c", code, what], capture_output=True, text=True, timeout=300,
                          preexec_fn=_limited)


@pytest.mark.parametrize("what", ["netcdf", "text"])
def test_atomic_writers_past_a_file_size_limit(what, tmp_path):
    """granpipe.datasets.write_netcdf and granpipe.report.write_text, as the rules'
    scripts call them: a WriteError naming the file (netCDF's own message is just
    "HDF error"), and nothing left in the folder."""
    path = tmp_path / ("out.nc" if what == "netcdf" else "out.rst")
    proc = _write_in_child(what, path)
    assert proc.returncode == 1
    assert f"granpipe.tempfiles.WriteError: {path}: cannot be written" in proc.stderr, proc.stderr[-2000:]
    assert "ulimit -f" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_write_error_is_an_os_error_naming_the_file(tmp_path, monkeypatch):
    """In process: the error the CLI and the rules see, and no temporary file left."""
    def full(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "dump_to_store", full)   # where write_netcdf hands xarray the data
    with pytest.raises(WriteError, match=r"out.nc: cannot be written: No space left on device \(.* MB free"):
        write_netcdf(xr.Dataset(), tmp_path / "out.nc")
    monkeypatch.setattr("pathlib.Path.write_text", full)
    with pytest.raises(OSError, match="out.rst: cannot be written: No space left"):
        write_text(tmp_path / "out.rst", "x")
    assert list(tmp_path.iterdir()) == []


def _full(*args, **kwargs):
    raise OSError(28, "No space left on device")


def test_atomic_flushes_the_file_to_disk_before_the_rename(tmp_path, monkeypatch):
    """A rename before the data reach the disk can leave an empty target after a crash."""
    events = []
    fsync, replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append("fsync"), fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (events.append("replace"), replace(a, b))[1])
    with atomic(tmp_path / "out.bin") as tmp:
        tmp.write_bytes(b"data")
    assert events == ["fsync", "replace"]
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"] and (tmp_path / "out.bin").read_bytes() == b"data"


def test_a_checkpoint_is_renamed_without_a_flush_and_an_empty_one_is_made_again(tmp_path, monkeypatch):
    """A checkpoint skips the flush (most of its cost): what a crash can leave of
    it, an empty or torn file, fails its magic or CRC and its run is made again."""
    events = []
    monkeypatch.setattr(os, "fsync", lambda fd: events.append("fsync"))
    path = batchfile.save_checkpoint(tmp_path, "k1", {"run": xr.Dataset({"x": ("t", np.arange(3.0))})})
    monkeypatch.undo()
    assert events == [] and list(batchfile.load_checkpoints(tmp_path)) == ["k1"]
    path.write_bytes(b"")
    assert batchfile.load_checkpoints(tmp_path) == {}


@pytest.mark.parametrize("error, raised", [(OSError(28, "No space left on device"), WriteError),
                                           (ValueError("not a write error"), ValueError),
                                           (KeyboardInterrupt(), KeyboardInterrupt)])
def test_atomic_leaves_nothing_and_names_the_file_of_a_failed_write(tmp_path, error, raised):
    (tmp_path / "out.bin").write_bytes(b"before")
    with pytest.raises(raised) as err:
        with atomic(tmp_path / "out.bin") as tmp:
            tmp.write_bytes(b"half")
            raise error
    assert (raised is not WriteError) or f"{tmp_path / 'out.bin'}: cannot be written: No space left" in str(err.value)
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"] and (tmp_path / "out.bin").read_bytes() == b"before"


def test_a_checkpoint_and_an_animation_past_a_full_disk_name_their_file(tmp_path, monkeypatch):
    """The other atomic writers: granpipe.batchfile.save_checkpoint and granpipe.animation."""
    monkeypatch.setattr("builtins.open", _full)
    with pytest.raises(WriteError, match=r"/k1.ckpt: cannot be written: No space left"):
        batchfile.save_checkpoint(tmp_path, "k1", {"run": xr.Dataset({"x": ("t", np.zeros(3))})})
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []

    def half_written(path, frames, fps, size_px):
        Path(path).write_bytes(b"GIF89a")
        _full()

    monkeypatch.setitem(animation.WRITERS, ".gif", half_written)
    scene = Scene.from_dict({"grains": {"N": 2}, "integration": {"periods": 3},
                             "observables": {"trajectory_windows": [[2, 3]]}})
    with pytest.raises(WriteError, match=r"chain.gif: cannot be written: No space left"):
        animation.animate(simulate(scene, progress=False), tmp_path / "chain.gif", fps=5, size=(160, 160))
    assert list(tmp_path.iterdir()) == []
