"""simulate.run_kernel calls the kernel in chunks of about CHUNK_S seconds, so
that a signal waits at most that long (the timing itself: tests/test_nothing_lost.py)."""

from __future__ import annotations

import pytest

from granpipe import simulate as sim
from granpipe.scene import Scene


@pytest.mark.parametrize(("last_periods", "last_s", "expected"), [
    (1, 5.0, 1),          # a first call that compiled: stay at one period
    (1, 1e-4, 2),         # cheap periods: at most double
    (512, 0.01, 1024),
    (1000, 0.4, 500),     # a call that took twice CHUNK_S halves the next
    (3, 2.0, 1),          # periods longer than CHUNK_S: one at a time
    (4, 0.0, 8),          # a call too fast for the clock
])
def test_next_chunk_fits_the_time_budget(last_periods, last_s, expected):
    assert sim.next_chunk_periods(last_periods, last_s) == expected


def test_a_run_is_cut_into_chunks_that_cover_every_period_once(monkeypatch):
    calls = []
    kernel = sim.RUNNERS["event"]

    def recording(bits, params, state, recordings, first, last):
        calls.append((first, last))
        return kernel(bits, params, state, recordings, first, last)

    monkeypatch.setitem(sim.RUNNERS, "event", recording)
    whole = sim.simulate(Scene.from_dict({"integration": {"periods": 300}}), progress=False)
    assert calls[0] == (0, 1) and calls[-1][1] == 300
    assert all(a[1] == b[0] for a, b in zip(calls, calls[1:]))
    assert 1 < len(calls) < 300
    monkeypatch.setitem(sim.RUNNERS, "event", kernel)
    monkeypatch.setattr(sim, "next_chunk_periods", lambda *_: 300)   # one call after the first
    once = sim.simulate(Scene.from_dict({"integration": {"periods": 300}}), progress=False)
    for name in whole.data_vars:
        assert whole[name].values.tobytes() == once[name].values.tobytes(), name
