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
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr
import yaml

from granpipe.datasets import (DIGEST_ATTRIBUTE, CorruptDatasetError, content_digest, job_output_of,
                               open_dataset, open_rule_input, write_netcdf)
from granpipe.scene import Scene
from granpipe.simulate import simulate
from granpipe.variables import make_dataset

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


LONG_RUNS = {
    # event at the paper's point, ~0.3 ms a period: chunks of several hundred periods
    # (recording only the last periods, which it never reaches)
    "event": ["--periods", "1000000", "--transient", "999990"],
    # verlet at the paper's step, 2e6 steps a period: chunks of about one period
    "verlet": ["--periods", "100000", "--integrator", "verlet", "--dt", "1e-8"],
}


def _cpu_s(pid: int) -> float:
    """CPU seconds (user and system) the process has used so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_with_cpu_s(proc: subprocess.Popen, timeout_s: float) -> tuple[int, float]:
    """The exit status, and the CPU seconds the process used in all."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    code = proc.wait(timeout=timeout_s)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return code, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


@pytest.mark.parametrize("integrator", list(LONG_RUNS))
@pytest.mark.parametrize("sig", SIGNALS)
def test_a_signal_at_a_random_moment_of_a_long_run_is_honoured_at_once(sig, integrator, tmp_path):
    """Kernel calls last about simulate.CHUNK_S (0.2 s) of the process's time, the
    handler runs between them, and the exit skips Python's finalization
    (interrupts.leave_now): the process uses under 0.6 CPU seconds after the
    signal, sent at a random moment (seed printed) after the kernel has run for
    3 s, and writes no output. Measured 0.03-0.25 s, quiet or with three busy
    processes on two cores; 0.5-0.8 s with the finalization. CPU time, not wall
    time: on a loaded machine (CI) the same exit took 1.6-3.6 s of wall time.
    The wall-time bound only catches a hang."""
    seed = int.from_bytes(os.urandom(4), "little")
    delay_s = np.random.default_rng(seed).uniform(0.0, 1.0)
    print(f"seed {seed}: the signal {delay_s:.3f} s after the progress bar")
    out = tmp_path / "results"
    out.mkdir()
    proc, err = _start([*LONG_RUNS[integrator], "--progress", "-o", str(out / "run.nc")], tmp_path)
    _wait_for(lambda: b"\r[" in b"".join(err), 120, proc, "the progress bar")
    time.sleep(delay_s)
    cpu_at_signal_s = _cpu_s(proc.pid)
    proc.send_signal(sig)
    code, cpu_s = _wait_with_cpu_s(proc, timeout_s=30)
    assert code == 128 + sig
    assert cpu_s - cpu_at_signal_s < 0.6, f"{cpu_s - cpu_at_signal_s:.2f} CPU s after the signal"
    assert list(out.iterdir()) == []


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
    """In process: an interrupt while the file is written removes the temporary file and
    leaves an existing output untouched."""
    ds = simulate(Scene().replace(integration={"dt_s": 1.0e-7, "periods": 2}), progress=False)
    path = write_netcdf(ds, tmp_path / "run.nc")
    before = path.read_bytes()

    def half_write(self, store, *args, **kwargs):
        store.ds.createDimension("period", 2)     # the temporary file exists, part-written
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "dump_to_store", half_write)   # where write_netcdf hands xarray the data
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


# --- checksummed data (issue 14): damage in the middle of the data is detected ----

def _flip(path: Path, offset: int, out: Path) -> Path:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    out.write_bytes(bytes(data))
    return out


@pytest.fixture(scope="module")
def large_file(tmp_path_factory):
    """A file made mostly of one incompressible variable (4 MB of random
    positions), with a known, uncompressed time coordinate."""
    n = 100_000
    rng = np.random.default_rng(7)
    time = np.arange(n) * 1.0e-6 + 0.125
    ds = make_dataset({"x": rng.random((n, 5))}, {"time": time, "grain": np.arange(5)},
                      {"scene": Scene().to_json(), "E_note": 1.5})
    return write_netcdf(ds, tmp_path_factory.mktemp("large") / "run.nc"), time


def test_every_variable_carries_chunk_checksums_or_is_small_and_in_the_digest(large_file):
    path, _ = large_file
    with netCDF4.Dataset(path) as nc:
        for name, var in nc.variables.items():
            if name == "grain":   # 5 integers: stored outside chunks, covered by the digest
                assert var.chunking() == "contiguous" and not var.filters()["fletcher32"]
            else:
                assert var.filters()["fletcher32"], name
        assert nc.variables["x"].filters()["zlib"]


def test_flipped_byte_in_the_middle_of_the_data_is_detected(large_file, tmp_path):
    path, _ = large_file
    bad = _flip(path, path.stat().st_size // 2, tmp_path / "run.nc")
    netCDF4.Dataset(bad).close()   # the header is intact: a header-only check passes it
    with xr.open_dataset(bad, engine="netcdf4") as lazy:   # lazily opened: nothing read yet
        with pytest.raises(RuntimeError, match="HDF error"):
            lazy.x.load()
    with pytest.raises(CorruptDatasetError, match=r"run.nc: not a readable netCDF"):
        open_dataset(bad)


def test_flipped_byte_in_an_uncompressed_coordinate_is_detected(large_file, tmp_path):
    """Coordinates are stored uncompressed: before the checksums a flip in the
    time coordinate changed a time silently (compressed data had zlib's own check)."""
    path, time = large_file
    data = path.read_bytes()
    offset = data.find(time[50_000:50_002].tobytes())
    assert offset > 0, "the time coordinate's bytes are not where the test looks"
    bad = _flip(path, offset + 3, tmp_path / "run.nc")
    netCDF4.Dataset(bad).close()
    with pytest.raises(CorruptDatasetError, match="run.nc"):
        open_dataset(bad)


def test_flipped_byte_in_a_scalar_or_an_attribute_is_detected(good_summary, tmp_path):
    """Scalars (most of a summary) sit outside any chunk: before the digest a
    flip in E_t changed it silently. Attributes sit in the header, which
    HDF5 checksums itself; the digest covers them too."""
    path, summary = good_summary
    data = path.read_bytes()
    offset = data.find(np.float64(summary.E_t).tobytes())
    assert offset > 0
    with pytest.raises(CorruptDatasetError, match="do not match their checksum"):
        open_dataset(_flip(path, offset + 2, tmp_path / "summary.nc"))
    offset = data.find(b'"eta_sep": 0.9')
    assert offset > 0
    bad = bytearray(data)
    bad[offset + len(b'"eta_sep": 0.')] = ord("8")
    (tmp_path / "scene.nc").write_bytes(bytes(bad))
    with pytest.raises(CorruptDatasetError, match="scene.nc"):   # HDF5's header checksum, or the digest
        open_dataset(tmp_path / "scene.nc")


@pytest.fixture(scope="module")
def good_summary(tmp_path_factory):
    from granpipe.analysis import summarize_run

    scene = Scene().replace(integration={"dt_s": 1.0e-7, "periods": 8, "transient_periods": 2})
    summary = summarize_run(simulate(scene, progress=False), window=(2, 8), energy_window=(4, 8))
    path = write_netcdf(summary, tmp_path_factory.mktemp("summary") / "G20.nc")
    return path, summary


def test_summary_round_trips_its_digest(good_summary):
    """No false alarm: every kind of scalar, small array (floats with NaN, bools, integers)
    and attribute of a summary reads back to its digest."""
    path, summary = good_summary
    back = open_dataset(path)
    unchunked = [name for name, var in back.variables.items() if var.ndim and var.encoding.get("contiguous")]
    assert {"phase_locked", "mean_impact_phase", "state_start", "wall"} - {"wall"} <= set(unchunked)
    assert back.attrs[DIGEST_ATTRIBUTE] == content_digest(back, unchunked)
    assert float(back.E_t) == float(summary.E_t)


def test_flipped_byte_in_a_small_array_is_detected(good_summary, tmp_path):
    """A small array sits outside any chunk (granpipe.datasets.SMALL_BYTES): the digest
    covers it, as it covers the scalars."""
    path, summary = good_summary
    data = path.read_bytes()
    offset = data.find(summary.mean_impact_phase.values.astype(np.float64).tobytes())
    assert offset > 0
    with pytest.raises(CorruptDatasetError, match="do not match their checksum"):
        open_dataset(_flip(path, offset + 1, tmp_path / "summary.nc"))


def test_a_file_of_chunked_arrays_only_reads_as_before(good_summary, tmp_path):
    """A file written before small arrays were stored contiguous: its digest covers its
    scalars alone, and it reads without a false alarm."""
    import granpipe.datasets as datasets

    _, summary = good_summary
    old = datasets.SMALL_BYTES
    try:
        datasets.SMALL_BYTES = 0
        path = write_netcdf(summary, tmp_path / "old.nc")
    finally:
        datasets.SMALL_BYTES = old
    with netCDF4.Dataset(path) as nc:
        assert all(var.chunking() != "contiguous" for var in nc.variables.values() if var.ndim)
    assert float(open_dataset(path).E_t) == float(summary.E_t)


def test_file_without_checksums_still_reads(tmp_path):
    """Files written before the checksums (no digest attribute) are read as before."""
    ds = make_dataset({"kinetic_energy": np.arange(3.0)}, {"period": np.arange(3)}, {"scene": "{}"})
    ds.to_netcdf(tmp_path / "old.nc", engine="netcdf4")
    assert open_dataset(tmp_path / "old.nc").kinetic_energy.values.tolist() == [0.0, 1.0, 2.0]


# --- a rule that meets a damaged input has it rebuilt -----------------------------

def _results_tree(root: Path, source: Path) -> dict[str, Path]:
    batch = root / "results" / "runs" / "f50_N5_phi0.5" / "b001.nc"
    other = root / "results" / "runs" / "f50_N5_phi0.5" / "b002.nc"
    sweep = root / "results" / "sweeps" / "fig5_energy.nc"
    for folder in (batch.parent, sweep.parent):
        folder.mkdir(parents=True)
    data = source.read_bytes()
    for target in (batch, other, sweep):
        target.write_bytes(data)
    return {"batch": batch, "other": other, "sweep": sweep}


def test_rule_input_damaged_removes_its_batch_file(good_summary, tmp_path, monkeypatch):
    path, _ = good_summary
    tree = _results_tree(tmp_path, path)
    monkeypatch.chdir(tmp_path)
    relative = Path("results/runs/f50_N5_phi0.5/b001.nc")
    data = bytearray(relative.read_bytes())
    data[: len(data) // 2] = b"\0" * (len(data) // 2)
    relative.write_bytes(bytes(data))
    with pytest.raises(CorruptDatasetError) as err:
        open_rule_input(f"{relative}::G20_r0")   # a run in the batch file
    message = str(err.value)
    assert str(relative) in message and f"removed {relative}" in message
    assert "the next snakemake run rebuilds it" in message
    assert not tree["batch"].exists()   # the job's output: snakemake reruns the job
    assert tree["other"].exists() and tree["sweep"].exists()


def test_rule_input_damaged_single_file_is_removed_alone(good_summary, tmp_path):
    path, _ = good_summary
    tree = _results_tree(tmp_path, path)
    sweep = tree["sweep"]
    sweep.write_bytes(sweep.read_bytes()[:-100])
    with pytest.raises(CorruptDatasetError, match="removed .*fig5_energy.nc"):
        open_rule_input(sweep)
    assert not sweep.exists() and sweep.parent.exists() and tree["batch"].exists()


def test_rule_input_intact_or_missing_removes_nothing(good_summary, tmp_path):
    path, _ = good_summary
    tree = _results_tree(tmp_path, path)
    assert float(open_rule_input(tree["batch"]).E_t) > 0
    with pytest.raises(FileNotFoundError):
        open_rule_input(tree["batch"].parent / "b099.nc")
    assert sorted(p.name for p in tree["batch"].parent.iterdir()) == ["b001.nc", "b002.nc"]


def test_job_output_of():
    assert job_output_of("results/runs/s/b001.nc::G1_r0") == Path("results/runs/s/b001.nc")
    assert job_output_of("/x/results/summaries/s/b001.nc::G1_r2") == Path("/x/results/summaries/s/b001.nc")
    assert job_output_of("results/sweeps/fig5.nc") == Path("results/sweeps/fig5.nc")


@pytest.mark.slow
def test_workflow_rebuilds_a_run_whose_data_is_damaged(tmp_path):
    """The whole loop, for real: a batch file damaged in its data (a flipped byte
    in the time coordinate) passes the parse-time header check; the Fig. 4 job
    that reads it fails naming the file and removes it; the next
    snakemake run simulates the batch again and draws the figure."""
    from test_workflow import TINY, Workflow

    work = Workflow.create(tmp_path, TINY)
    runs = Path("results/runs/f50_N5_phi0.5/b020.nc")
    target = "results/figures/fig4_collisions.png"
    work.snakemake(target)
    run = work.root / runs
    time_s = open_dataset(f"{run}::G20_r0").time.values
    offset = run.read_bytes().find(time_s[len(time_s) // 2:len(time_s) // 2 + 2].tobytes())
    assert offset > 0
    made = run.stat()
    _flip(run, offset + 3, run)
    os.utime(run, ns=(made.st_atime_ns, made.st_mtime_ns))  # silent damage: the file's time unchanged
    planned = work.snakemake("--dry-run", target)
    assert "Nothing to be done" in planned.stdout + planned.stderr   # its header is sound
    failed = work.snakemake(target, "--forcerun", target, check=False)   # --forcerun takes a list
    assert failed.returncode != 0
    log = (work.root / "results" / "logs" / "figures" / "fig4_collisions.log").read_text()
    assert f"{runs}: not a readable netCDF" in log and f"removed {runs}" in log, log
    assert not run.exists()
    rebuilt = work.snakemake(target)
    assert "rule simulate" in rebuilt.stdout + rebuilt.stderr
    assert np.array_equal(open_dataset(f"{run}::G20_r0").time.values, time_s)
