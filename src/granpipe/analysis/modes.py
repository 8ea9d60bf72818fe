"""Resonant mode: how many grains resonate (n) and NRM / PRM / CRM.

Rule, applied to a set of periods (a window, a state or a segment) at each wall
separately:

1. ``count_mode``: the most frequent number of impacts (wall-force peaks) per
   period; ``count_regularity``: the fraction of periods with exactly that count.
2. ``resultant``: the resultant length R of the phases of the period's
   largest impact (:func:`granpipe.analysis.phase.circular_mean_phase`).
3. The wall is *locked* when ``count_mode >= 1``,
   ``count_regularity >= LOCK_MIN_COUNT_REGULARITY`` (0.8) and
   ``R >= LOCK_MIN_RESULTANT`` (0.9).

Then ``n = min(count_mode_left, count_mode_right, N)`` if both walls are locked,
else ``n = 0``; the mode is NRM for n = 0, CRM for n = N and PRM in between.

Why these thresholds: SPEC section 3 says that n is the number of impacts at
one wall per period once the motion is locked to the drive, and that resonant
grains meet both walls, hence the smaller count of two locked walls. 0.9 sits
far from both random and locked phases (see
:data:`granpipe.analysis.phase.LOCK_MIN_RESULTANT`, its one home); 0.8 lets a
locked run miss or split an occasional peak.
A chain resting against one wall is "locked" there with one impact per period
but never reaches the other wall: n = 0, as it should.

Diagnostics (all kept in the summary, per wall): count_mode, count_regularity,
mean_phase, resultant, locked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granpipe.analysis.phase import LOCK_MIN_RESULTANT, circular_mean_phase

LOCK_MIN_COUNT_REGULARITY = 0.8
MODES = ("NRM", "PRM", "CRM")


@dataclass(frozen=True)
class Classification:
    """The mode of a set of periods and the per-wall evidence behind it."""

    n_resonant: int
    mode: str
    count_mode: np.ndarray          # (wall,) impacts per period, most frequent
    count_regularity: np.ndarray    # (wall,) fraction of periods with count_mode
    mean_count: np.ndarray          # (wall,) mean impacts per period
    mean_phase: np.ndarray          # (wall,) circular mean of the largest-impact phase [periods]
    resultant: np.ndarray           # (wall,) resultant length of those phases
    locked: np.ndarray              # (wall,) bool

    @property
    def mode_index(self) -> int:
        return MODES.index(self.mode)


def mode_name(n_resonant: int, n_grains: int) -> str:
    if n_resonant <= 0:
        return "NRM"
    return "CRM" if n_resonant >= n_grains else "PRM"


def classify(impact_count: np.ndarray, largest_impact_phase: np.ndarray, n_grains: int) -> Classification:
    """Classify periods from their impact counts and largest-impact phases,
    both (period, wall) with walls (left, right); see the module rule."""
    counts = np.asarray(impact_count, dtype=np.int64)
    if counts.shape[0] == 0 or (counts < 0).any():
        raise ValueError("classify needs at least one period, all with recorded impacts (count >= 0)")
    count_mode = np.array([np.bincount(c).argmax() for c in counts.T])
    regularity = (counts == count_mode).mean(axis=0)
    stats = [circular_mean_phase(p) for p in np.asarray(largest_impact_phase, dtype=float).T]
    mean_phase = np.array([s[0] for s in stats])
    resultant = np.array([s[1] for s in stats])
    locked = ((count_mode >= 1) & (regularity >= LOCK_MIN_COUNT_REGULARITY)
              & (np.nan_to_num(resultant) >= LOCK_MIN_RESULTANT))
    n = int(min(count_mode.min(), n_grains)) if locked.all() else 0
    return Classification(n_resonant=n, mode=mode_name(n, n_grains), count_mode=count_mode,
                          count_regularity=regularity, mean_count=counts.mean(axis=0),
                          mean_phase=mean_phase, resultant=resultant, locked=locked)
