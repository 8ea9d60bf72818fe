"""Contact durations per kind, beside the closed-form Hertz durations.

Kinds: ``grain_wall`` (episode_contact 0 or N) and ``grain_grain``
(1..N-1). For each episode the closed-form durations come from
:mod:`granpipe.physics` at the episode's measured entry speed: tau_gw with the
wall stiffness and the grain mass, tau_gg with the grain stiffness and the
reduced mass m/2, both elastic (the paper's) and with the separation slowed by
eta_sep (``contact_duration_s``). Episodes that start at rest (entry speed
0, a grain pushed from touching) have no closed form and are left out.

=========================  ==============  =======  ==================================================
name                       dims            units    meaning
=========================  ==============  =======  ==================================================
contact_episodes           (contact_kind)  1        episodes with a positive entry speed in the window
contact_entry_speed        (contact_kind)  m s-1    median entry speed
contact_duration_T         (contact_kind)  1        median measured duration / T
contact_duration_theory_T  (contact_kind)  1        median closed-form duration (with eta_sep) / T
contact_duration_elastic_T (contact_kind)  1        median elastic tau_gw or tau_gg / T
contact_duration_ratio     (contact_kind)  1        median of measured / closed form (with eta_sep)
=========================  ==============  =======  ==================================================

Medians, because two impacts that merge into one contact (SPEC section 3) make
a few episodes much longer than a single collision.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from granpipe import physics

CONTACT_KINDS = ("grain_wall", "grain_grain")


def contact_kind(episode_contact: np.ndarray, n_grains: int) -> np.ndarray:
    """0 for grain-wall, 1 for grain-grain (index into :data:`CONTACT_KINDS`)."""
    contact = np.asarray(episode_contact)
    return np.where((contact == 0) | (contact == n_grains), 0, 1)


def episode_durations(ds: xr.Dataset, scene, first_period: int, end_period: int) -> dict[str, np.ndarray]:
    """Per episode starting in periods [first_period, end_period) with a
    positive entry speed: kind, entry speed [m/s], measured, closed-form and
    elastic durations [s]."""
    d = physics.derive(scene)
    start = ds.variables["episode_start"].values
    speed = ds.variables["episode_entry_speed"].values
    # counted from the run's own first period, as the windows are (a continued
    # run's times are absolute, its period coordinate starts at the parent's end)
    first = int(ds.variables["period"].values[0]) if "period" in ds.coords and ds.variables["period"].size else 0
    period = np.floor(start / d.period_s) - first
    use = (period >= first_period) & (period < end_period) & (speed > 0.0)
    kind = contact_kind(ds.variables["episode_contact"].values[use], scene.grains.N)
    speed = speed[use]
    stiffness = np.where(kind == 0, d.k_wall, d.k_grain)
    reduced_mass = np.where(kind == 0, d.mass_kg, d.mass_kg / 2.0)
    eta = scene.contact.eta_sep
    # the closed forms are plain arithmetic, so they take arrays as they are
    theory = physics.contact_duration_s(stiffness, reduced_mass, speed, eta)
    elastic = physics.elastic_duration_s(stiffness, reduced_mass, speed)
    measured = ds.variables["episode_end"].values[use] - start[use]
    return {"kind": kind, "entry_speed_m_s": speed, "measured_s": measured,
            "theory_s": theory, "elastic_s": elastic}


def _median(values: np.ndarray) -> float:
    return float(np.median(values)) if values.size else float("nan")


DURATION_VARIABLES = ("contact_episodes", "contact_entry_speed", "contact_duration_T",
                      "contact_duration_theory_T", "contact_duration_elastic_T", "contact_duration_ratio")


def unrecorded_duration_table() -> dict[str, np.ndarray]:
    """The module table for a run without contact episodes: all NaN."""
    return {name: np.full(len(CONTACT_KINDS), np.nan) for name in DURATION_VARIABLES}


def duration_table(ds: xr.Dataset, scene, first_period: int, end_period: int) -> dict[str, np.ndarray]:
    """The module table's variables, each (contact_kind,)."""
    period_s = 1.0 / scene.drive.frequency_Hz
    ep = episode_durations(ds, scene, first_period, end_period)
    table = {name: np.full(len(CONTACT_KINDS), np.nan) for name in (
        "contact_entry_speed", "contact_duration_T", "contact_duration_theory_T",
        "contact_duration_elastic_T", "contact_duration_ratio")}
    table["contact_episodes"] = np.zeros(len(CONTACT_KINDS), dtype=np.int64)
    for k in range(len(CONTACT_KINDS)):
        sel = ep["kind"] == k
        table["contact_episodes"][k] = int(sel.sum())
        table["contact_entry_speed"][k] = _median(ep["entry_speed_m_s"][sel])
        table["contact_duration_T"][k] = _median(ep["measured_s"][sel]) / period_s
        table["contact_duration_theory_T"][k] = _median(ep["theory_s"][sel]) / period_s
        table["contact_duration_elastic_T"][k] = _median(ep["elastic_s"][sel]) / period_s
        table["contact_duration_ratio"][k] = _median(ep["measured_s"][sel] / ep["theory_s"][sel])
    return table
