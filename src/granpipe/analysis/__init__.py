"""Analysis of granpipe runs: steady state and switches, impacts, collision
phase, resonant mode, energy, sweeps. Pure functions over xarray Datasets.

Public API:

* :func:`summarize_run` -- one run's Dataset in, its summary out
  (:mod:`granpipe.analysis.summary` tabulates the outputs);
* :func:`aggregate` -- summaries in, one sweep Dataset on Gamma, phi, N, f;
* :func:`fit_phase_vs_gamma` -- a sweep in, the linear fit of the collision
  phase against Gamma per wall.
"""

from granpipe.analysis.phase import WALL_EXTREME_PHASE, circular_mean_phase, fit_phase_vs_gamma
from granpipe.analysis.modes import classify
from granpipe.analysis.summary import summarize_run
from granpipe.analysis.sweep import aggregate

__all__ = ["summarize_run", "aggregate", "fit_phase_vs_gamma", "classify", "circular_mean_phase",
           "WALL_EXTREME_PHASE"]
