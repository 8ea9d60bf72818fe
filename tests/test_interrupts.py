"""A Ctrl-C or SIGTERM is never lost: Python drops an exception raised in a
weakref callback or a ``__del__``, where matplotlib's transforms caught a
signal during a render, and the render went on (found under load, by
tests/test_animation.py's interrupted render). Each case here puts the
signal exactly there, so the outcome does not depend on timing."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

# each case raises the signal inside a finaliser on purpose: the warning is the swallowing
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")

from granpipe import animation, cli, interrupts
from granpipe.cli import main
from granpipe.datasets import write_netcdf
from granpipe.scene import Scene
from granpipe.simulate import simulate


class _SignalInFinaliser:
    """Raises ``sig`` while Python finalises it, where the handler's exception is ignored."""

    def __init__(self, sig: int):
        self.sig = sig

    def __del__(self):
        signal.raise_signal(self.sig)


def test_a_signal_swallowed_in_a_finaliser_is_raised_again_by_check():
    with interrupts.handled():
        _SignalInFinaliser(signal.SIGTERM)   # "Exception ignored in ... __del__"
        with pytest.raises(interrupts.Interrupted) as raised:
            interrupts.check()
    assert raised.value.exit_status == 128 + signal.SIGTERM
    interrupts.check()   # outside the block nothing is pending


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    scene = Scene.from_dict({"drive": {"Gamma": 20}, "integration": {"periods": 4},
                             "observables": {"trajectory_windows": [[2, 4]]}})
    return write_netcdf(simulate(scene), tmp_path_factory.mktemp("run") / "run.nc")


def test_a_render_whose_signal_was_swallowed_stops_at_the_next_frame(run_file, tmp_path, monkeypatch, capsys):
    drawn = []
    render = animation.ChainFrames.render

    def render_swallowing_a_signal(self, k):
        drawn.append(k)
        if k == 2:
            _SignalInFinaliser(signal.SIGINT)
        return render(self, k)

    monkeypatch.setattr(animation.ChainFrames, "render", render_swallowing_a_signal)
    out = tmp_path / "clips"
    assert main(["animate", str(run_file), "-o", str(out / "chain.gif"), "--fps", "10"]) == 128 + signal.SIGINT
    assert drawn == [0, 1, 2]
    assert not out.exists() or list(out.iterdir()) == []
    assert "interrupted by SIGINT; no output written" in capsys.readouterr().err


def test_a_simulation_whose_signal_was_swallowed_stops_after_its_kernel_call(tmp_path, monkeypatch, capsys):
    from granpipe import simulate as simulate_module

    updates = []

    class ProgressSwallowingASignal(simulate_module._Progress):
        def update(self, done):
            updates.append(done)
            _SignalInFinaliser(signal.SIGTERM)

    monkeypatch.setattr(simulate_module, "_Progress", ProgressSwallowingASignal)
    out = tmp_path / "run.nc"
    assert main(["simulate", "--gamma", "20", "--periods", "50", "-o", str(out)]) == 128 + signal.SIGTERM
    assert len(updates) == 1 and updates[0] < 50
    assert list(tmp_path.iterdir()) == []


def test_an_error_caused_by_a_swallowed_signal_reports_the_signal(run_file, tmp_path, monkeypatch, capsys):
    """matplotlib, left broken by the swallowed signal, fails on the next draw
    with an error of its own; the user pressed Ctrl-C, so that is what the
    exit says, without a traceback."""
    def render_broken_by_a_swallowed_signal(self, k):
        _SignalInFinaliser(signal.SIGINT)
        raise KeyError("a transform's child")

    monkeypatch.setattr(animation.ChainFrames, "render", render_broken_by_a_swallowed_signal)
    out = tmp_path / "clips"
    assert main(["animate", str(run_file), "-o", str(out / "chain.mp4")]) == 128 + signal.SIGINT
    assert not out.exists() or list(out.iterdir()) == []
    err = capsys.readouterr().err
    assert "interrupted by SIGINT" in err and "Traceback" not in err


def test_a_signal_inside_a_deferred_block_acts_at_its_end():
    """interrupts.deferred: the block runs to its end, the caller's handlers come back,
    and the signal then does what they say (here: Interrupted)."""
    finished = False
    with interrupts.handled():
        ours = signal.getsignal(signal.SIGTERM)
        with pytest.raises(interrupts.Interrupted) as raised:
            with interrupts.deferred():
                signal.raise_signal(signal.SIGTERM)
                finished = True
        assert signal.getsignal(signal.SIGTERM) is ours
    assert finished
    assert raised.value.exit_status == 128 + signal.SIGTERM


LOCK_HELD_AT_THE_SIGNAL = """
import signal, sys
import numpy as np
import xarray as xr
from xarray.backends import locks
from granpipe import interrupts
from granpipe.datasets import write_netcdf

original_acquire = locks.CombinedLock.acquire
original_dump = xr.Dataset.dump_to_store
writing = []
sent = []

def acquire_then_signal(self, *args, **kwargs):
    got = original_acquire(self, *args, **kwargs)
    if writing and not sent:
        sent.append(True)
        signal.raise_signal(signal.SIGTERM)   # the handler's exception would leave the lock held
    return got

def dump_to_store(self, *args, **kwargs):   # the data's write, after the file's creation
    writing.append(True)
    return original_dump(self, *args, **kwargs)

locks.CombinedLock.acquire = acquire_then_signal
xr.Dataset.dump_to_store = dump_to_store
ds = xr.Dataset({"energy": ("period", np.arange(10.0))}, attrs={"granpipe_version": "test"})
with interrupts.handled():
    try:
        write_netcdf(ds, sys.argv[1])
    except interrupts.Interrupted as exc:
        sys.exit(exc.exit_status)
sys.exit(0 if sent else 3)
"""


def test_a_signal_while_netcdf_holds_its_lock_leaves_no_file_and_no_hang(tmp_path):
    """A SIGTERM that lands while xarray holds (half of) its netCDF lock: the
    exception left the lock held and write_netcdf's close waited for it for ever,
    23 of 30 times when the signal came as the temporary file appeared (CI on
    9808d95, tests/test_nothing_lost.py::test_killed_while_writing_leaves_nothing).
    Now the write finishes, the signal acts after it, and the temporary file goes."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LOCK_HELD_AT_THE_SIGNAL, str(tmp_path / "run.nc")],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr[-2000:]
    assert list(tmp_path.iterdir()) == []


_LEAVE_NOW = """
import atexit, sys
from granpipe import interrupts

class Finalised:
    def __del__(self):
        print("finalised", file=sys.stderr)

kept = Finalised()   # finalised when Python clears __main__ at its exit
atexit.register(print, "atexit ran", file=sys.stderr)
sys.stdout.write("buffered")   # a pipe's stdout is block-buffered: lost unless flushed
interrupts.leave_now(143)
"""


def test_leave_now_runs_atexit_and_flushes_but_skips_the_finalisation():
    """What the interrupted command's exit keeps (its atexit functions, its last
    words) and what it skips (the finalisation, 0.3-0.5 s of garbage collection)."""
    proc = subprocess.run([sys.executable, "-c", _LEAVE_NOW], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 143
    assert proc.stdout == "buffered"
    assert "atexit ran" in proc.stderr
    assert "finalised" not in proc.stderr


def test_the_command_leaves_now_only_after_an_interrupt(monkeypatch):
    """cli.run: an interrupt's status leaves through leave_now, any other through SystemExit."""
    left = []
    monkeypatch.setattr(interrupts, "leave_now", lambda status: left.append(status))
    for status, leaves_now in [(0, False), (2, False), (128 + signal.SIGINT, True), (128 + signal.SIGTERM, True)]:
        monkeypatch.setattr(cli, "main", lambda: status)
        left.clear()
        with pytest.raises(SystemExit) as exited:
            cli.run()
        assert exited.value.code == status
        assert left == ([status] if leaves_now else [])
