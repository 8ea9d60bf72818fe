"""Resonant mode: how many grains resonate (n) and NRM / PRM / CRM.

A resonant state is an attractor locked to the drive; three things make it
one, and the rule reads all three, over a set of periods (a window, a state or
a segment):

1. **Phase lock**, at each wall: in at least LOCK_MIN_PRESENCE (0.8) of the
   periods the wall is hit at least once, and the phases of each period's
   largest impact have a resultant length R >= LOCK_MIN_RESULTANT (0.9)
   (:func:`granpipe.analysis.phase.circular_mean_phase`).
2. **The energy level** E_t / E_1, with E_1 the master-equation energy of one
   resonant grain (SPEC section 2): each resonant grain carries m v_g^2 / 2.
3. **The impact pattern**: the most frequent number of impacts per period at
   each wall (``count_mode``) and the fraction of periods with exactly that
   count (``count_regularity``).

Two values of n are computed side by side:

* ``n_energy`` (the rule): if both walls are phase-locked,
  n = round(E_t / E_1) clipped to 1..N; else 0.
* ``n_count`` (the earlier rule, kept for comparison): if both walls are
  phase-locked and their counts are regular (count_regularity >=
  LOCK_MIN_COUNT_REGULARITY, 0.8), n = min(count_mode_left, count_mode_right, N);
  else 0.

``n_resonant`` is ``n_energy``; ``rules_agree`` says whether the two agree.
The mode is NRM for n = 0, CRM for n = N and PRM in between.

Why the energy decides: near a mode boundary the outer grains lock to the
drive while the inner ones stay disordered and now and then add a weak extra
wall-force peak. At N = 5, phi = 0.5, f = 50 Hz, Gamma = 16, from the paper's
start, both walls are locked at R = 0.9994, but a period holds one impact in
only 60 % of the periods (two or three in the others), so the count rule says
NRM; the energy is 1.15 E_1, one resonant grain, as the paper describes the
point (PRM, the outer grains resonating). In locked states with regular
counts the two rules agree and E_t / (n E_1) lies within 2 % of 1 (measured
over 8 replicas at each of 7 Gammas for N = 3 and 5); phases drawn at random
give R of about 1/sqrt(m) over m periods, 0.1 over 100, far below 0.9.
A chain resting against one wall is locked there with one impact a period
but never reaches the other wall: n = 0, as it should.

Diagnostics (all kept in the summary, per wall): count_mode,
count_regularity, mean_count, impact_presence, mean_phase, resultant, locked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granpipe.analysis.phase import LOCK_MIN_RESULTANT, circular_mean_phase

LOCK_MIN_COUNT_REGULARITY = 0.8
LOCK_MIN_PRESENCE = 0.8
MODES = ("NRM", "PRM", "CRM")


@dataclass(frozen=True)
class Classification:
    """The mode of a set of periods and the evidence behind it."""

    n_resonant: int                 # the rule's n (n_energy)
    n_count: int                    # the count rule's n, for comparison
    mode: str
    energy_level: float             # E_t / E_1 over the periods
    count_mode: np.ndarray          # (wall,) impacts per period, most frequent
    count_regularity: np.ndarray    # (wall,) fraction of periods with count_mode
    mean_count: np.ndarray          # (wall,) mean impacts per period
    impact_presence: np.ndarray     # (wall,) fraction of periods with at least one impact
    mean_phase: np.ndarray          # (wall,) circular mean of the largest-impact phase [periods]
    resultant: np.ndarray           # (wall,) resultant length of those phases
    locked: np.ndarray              # (wall,) bool: the wall is phase-locked

    @property
    def mode_index(self) -> int:
        return MODES.index(self.mode)

    @property
    def rules_agree(self) -> bool:
        return self.n_resonant == self.n_count


def mode_name(n_resonant: int, n_grains: int) -> str:
    if n_resonant <= 0:
        return "NRM"
    return "CRM" if n_resonant >= n_grains else "PRM"


def energy_n(energy_level: float, n_grains: int) -> int:
    """The number of resonant grains that the energy level E_t / E_1 stands for, 1..N."""
    if not np.isfinite(energy_level):
        return 0
    return int(min(max(round(energy_level), 1), n_grains))


def classify(impact_count: np.ndarray, largest_impact_phase: np.ndarray, energy_level: np.ndarray,
             n_grains: int) -> Classification:
    """Classify periods from their impact counts and largest-impact phases, both
    (period, wall) with walls (left, right), and their energies over E_1
    (period,); see the module rule."""
    counts = np.asarray(impact_count, dtype=np.int64)
    if counts.shape[0] == 0 or (counts < 0).any():
        raise ValueError("classify needs at least one period, all with recorded impacts (count >= 0)")
    count_mode = np.array([np.bincount(c).argmax() for c in counts.T])
    regularity = (counts == count_mode).mean(axis=0)
    presence = (counts > 0).mean(axis=0)
    stats = [circular_mean_phase(p) for p in np.asarray(largest_impact_phase, dtype=float).T]
    mean_phase = np.array([s[0] for s in stats])
    resultant = np.array([s[1] for s in stats])
    locked = (presence >= LOCK_MIN_PRESENCE) & (np.nan_to_num(resultant) >= LOCK_MIN_RESULTANT)
    level = float(np.nanmean(energy_level))
    n_energy = energy_n(level, n_grains) if locked.all() else 0
    regular = (count_mode >= 1) & (regularity >= LOCK_MIN_COUNT_REGULARITY)
    n_count = int(min(count_mode.min(), n_grains)) if (locked & regular).all() else 0
    return Classification(n_resonant=n_energy, n_count=n_count, mode=mode_name(n_energy, n_grains),
                          energy_level=level, count_mode=count_mode, count_regularity=regularity,
                          mean_count=counts.mean(axis=0), impact_presence=presence, mean_phase=mean_phase,
                          resultant=resultant, locked=locked)
