"""Time-averaged chain energy and the master equation (SPEC section 2).

E_t is the mean over whole periods of the period-averaged kinetic plus elastic
energy; the master equation E_t ~= n m v_g^2 / 2 counts kinetic energy of the
n resonant grains only, so the elastic part is reported beside it.

===================  =====  ====  ===========================================================
name                 dims   units meaning
===================  =====  ====  ===========================================================
mean_kinetic_energy  ()     J     mean period-averaged kinetic energy
mean_elastic_energy  ()     J     mean period-averaged elastic energy
E_t                  ()     J     mean_kinetic_energy + mean_elastic_energy
E_t_over_N2          ()     J     E_t / N^2
master_energy        ()     J     master equation at the measured n (0 for NRM)
master_energy_n1     ()     J     E_1, the master equation at n = 1
E_t_over_nE1         ()     1     E_t / (n E_1); NaN for n = 0
===================  =====  ====  ===========================================================
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from granpipe import physics


def master_energy_J(scene, n_resonant: float) -> float:
    """Master-equation energy of a scene with ``n_resonant`` grains in resonance [J]."""
    d = physics.derive(scene)
    return physics.master_equation_energy_J(n_resonant, d.mass_kg, scene.grains.N, scene.grains.diameter_m,
                                            d.phi, d.amplitude_m, d.frequency_Hz)


def energy_stats(ds: xr.Dataset, scene, first_period: int, end_period: int,
                 n_resonant: int) -> dict[str, float]:
    """The module table's variables over periods [first_period, end_period)."""
    kinetic = float(np.nanmean(ds.variables["kinetic_energy"].values[first_period:end_period]))
    elastic = float(np.nanmean(ds.variables["elastic_energy"].values[first_period:end_period]))
    total = kinetic + elastic
    e1 = master_energy_J(scene, 1)
    return {
        "mean_kinetic_energy": kinetic,
        "mean_elastic_energy": elastic,
        "E_t": total,
        "E_t_over_N2": total / scene.grains.N**2,
        "master_energy": master_energy_J(scene, n_resonant),
        "master_energy_n1": e1,
        "E_t_over_nE1": total / (n_resonant * e1) if n_resonant > 0 else float("nan"),
    }
