"""How a run file stores a kernel state: the parts of a
:class:`granpipe.kernels.layout.KernelState` as variables ``<prefix>_*``
(granpipe.restart writes and reads them), and their size.

Light to import (no numpy): granpipe.resources counts the stored states of a
run's Dataset at the workflow's parse time.
"""

from __future__ import annotations

from granpipe.kernels import layout as L

STATE_PARTS = (
    ("x", "x", None), ("v", "v", None), ("a", "a", None),
    ("contact_phase", "contacts", L.CS_PHASE), ("contact_start", "contacts", L.CS_START),
    ("contact_entry_speed", "contacts", L.CS_ENTRY_SPEED), ("contact_peak_force", "contacts", L.CS_PEAK_FORCE),
    ("contact_peak_time", "contacts", L.CS_PEAK_TIME), ("contact_max_overlap", "contacts", L.CS_MAX_OVERLAP),
    ("detector_tracking", "detectors", L.PS_TRACKING),
    ("detector_candidate_force", "detectors", L.PS_CAND_FORCE),
    ("detector_candidate_time", "detectors", L.PS_CAND_TIME),
    ("detector_valley_force", "detectors", L.PS_VALLEY),
    ("kinetic_energy", "scalars", L.KS_KINETIC), ("elastic_energy", "scalars", L.KS_ELASTIC),
    ("left_wall_power", "scalars", L.KS_POWER_LEFT), ("right_wall_power", "scalars", L.KS_POWER_RIGHT),
    ("dissipation_rate", "scalars", L.KS_DISSIPATION), ("next_sample_time", "scalars", L.KS_NEXT_SAMPLE),
    ("time", "scalars", L.KS_TIME),
    ("steps", "counters", L.SC_STEP), ("events", "counters", L.SC_EVENTS),
    ("trajectory_window", "counters", L.SC_WINDOW),
)
"""(variable name after the prefix, KernelState field, column; None: the whole
array). Every named column of the layout is here (tests/test_continue.py)."""

PERIOD = "period"
"""The period index at the state, stored beside the parts as ``<prefix>_period``."""


def state_nbytes(n_grains: int) -> int:
    """Bytes of one stored state (``<prefix>_*`` with its period) of a chain of
    ``n_grains`` (granpipe.resources counts them in a run's Dataset)."""
    rows = {"x": n_grains, "v": n_grains, "a": n_grains, "contacts": n_grains + 1, "detectors": 2}
    return 8 * (sum(rows.get(field, 1) for _, field, _ in STATE_PARTS) + 1)
