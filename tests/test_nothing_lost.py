"""Nothing lost (issue 6): an interrupted run leaves no output and no stray
temporary file; a damaged netCDF is refused, never read.

`granpipe simulate` runs in a subprocess and is killed by SIGINT or SIGTERM
either mid-simulation or mid-write (the temporary file exists); the output
folder must then be empty. The Snakemake half (the next `snakemake` reruns
only the killed job; a corrupt file under results/ is rebuilt) is not tested
here yet: see the issue-6 report.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from granpipe.datasets import CorruptDatasetError, open_dataset, write_netcdf
from granpipe.scene import Scene
from granpipe.simulate import simulate

SIGNALS = [pytest.param(signal.SIGINT, id="SIGINT"), pytest.param(signal.SIGTERM, id="SIGTERM")]


def _start(args: list[str], cwd: Path) -> tuple[subprocess.Popen, list[bytes]]:
    proc = subprocess.Popen([sys.executable, "-m", "granpipe.cli", "simulate", *args],
                            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    err: list[bytes] = []

    def drain():
        for chunk in iter(lambda: proc.stderr.read1(256), b""):
            err.append(chunk)

    threading.Thread(target=drain, daemon=True).start()
    return proc, err


def _wait_for(condition, timeout_s: float, proc: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if proc.poll() is not None:
            pytest.fail(f"granpipe exited ({proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.001)


@pytest.mark.parametrize("sig", SIGNALS)
def test_killed_mid_simulation_leaves_nothing(sig, tmp_path):
    """Killed once the progress bar shows the kernel running (after 3 s)."""
    out = tmp_path / "results"
    out.mkdir()
    proc, err = _start(["--periods", "200", "--integrator", "verlet", "--dt", "1e-8", "--progress", "-o", str(out / "run.nc")], tmp_path)
    _wait_for(lambda: b"periods" in b"".join(err), 60, proc, "the progress bar")
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == 128 + sig
    assert list(out.iterdir()) == []
    assert b"no output written" in b"".join(err)


@pytest.mark.parametrize("sig", SIGNALS)
def test_killed_while_writing_leaves_nothing(sig, tmp_path):
    """Killed as soon as the temporary file appears: ~1e6 trajectory samples
    (120 MB) make the write last long enough to be hit."""
    out = tmp_path / "results"
    out.mkdir()
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({
        "integration": {"integrator": "verlet", "dt_s": 1.0e-7, "periods": 5},
        "observables": {"trajectory_windows": [[0, 5]], "trajectory_interval_s": 1.0e-7}}))
    proc, err = _start(["--scene", str(scene), "-o", str(out / "run.nc")], tmp_path)
    _wait_for(lambda: any(p.name.endswith(".tmp") for p in out.iterdir()), 120, proc, "the temporary file")
    proc.send_signal(sig)
    code = proc.wait(timeout=60)
    assert code == 128 + sig, f"exit {code}: the write finished before the signal? {b''.join(err)[-500:]!r}"
    assert list(out.iterdir()) == []


def test_interrupted_write_keeps_the_previous_file(tmp_path, monkeypatch):
    """In process: an interrupt inside to_netcdf removes the temporary file and
    leaves an existing output untouched."""
    ds = simulate(Scene().replace(integration={"dt_s": 1.0e-7, "periods": 2}), progress=False)
    path = write_netcdf(ds, tmp_path / "run.nc")
    before = path.read_bytes()

    def half_write(self, target, *args, **kwargs):
        Path(target).write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 1000)
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", half_write)
    with pytest.raises(KeyboardInterrupt):
        write_netcdf(ds, path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]
    assert path.read_bytes() == before


# --- damaged files are detected ----------------------------------------------

@pytest.fixture(scope="module")
def good_file(tmp_path_factory):
    scene = Scene().replace(integration={"dt_s": 1.0e-7, "periods": 3},
                            observables={"trajectory_windows": [[0, 3]], "trajectory_interval_s": 1.0e-4})
    path = write_netcdf(simulate(scene, progress=False), tmp_path_factory.mktemp("good") / "run.nc")
    return path


def test_good_file_reads_back(good_file):
    ds = open_dataset(good_file)
    assert ds.attrs["granpipe_version"] and np.isfinite(ds.energy_start.values).all()


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.9, 0.99])
def test_truncated_file_is_refused(good_file, tmp_path, fraction):
    data = good_file.read_bytes()
    bad = tmp_path / "run.nc"
    bad.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(CorruptDatasetError, match="run.nc"):
        open_dataset(bad)


def test_file_missing_its_last_byte_is_refused(good_file, tmp_path):
    bad = tmp_path / "run.nc"
    bad.write_bytes(good_file.read_bytes()[:-1])
    with pytest.raises(CorruptDatasetError):
        open_dataset(bad)


def test_garbage_file_is_refused(tmp_path):
    bad = tmp_path / "run.nc"
    bad.write_bytes(os.urandom(4096))
    with pytest.raises(CorruptDatasetError):
        open_dataset(bad)


def test_foreign_netcdf_is_refused(tmp_path):
    path = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(path, engine="netcdf4")
    with pytest.raises(CorruptDatasetError, match="not written by granpipe"):
        open_dataset(path)
