"""The variable registry: every variable a granpipe dataset may hold, once.

Each variable is registered with its dimensions, units and meaning;
:func:`make_dataset` checks each variable against the registry and attaches
the CF attributes (``units``, ``long_name``, ``description``), so no code
sprinkles metadata by hand. I/O lives in granpipe.datasets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import xarray as xr

from granpipe import __version__

@dataclass(frozen=True)
class Variable:
    dims: tuple[str, ...]
    units: str
    long_name: str
    description: str = ""


REGISTRY: dict[str, Variable] = {}


def register(name: str, dims: tuple[str, ...], units: str, long_name: str, description: str = "") -> None:
    if name in REGISTRY:
        raise ValueError(f"variable {name!r} registered twice")
    REGISTRY[name] = Variable(tuple(dims), units, long_name, description)


# --- coordinates ------------------------------------------------------------
register("grain", ("grain",), "1", "grain index, left to right")
register("wall", ("wall",), "1", "wall (left or right)")
register("period", ("period",), "1", "drive period index (period p spans [p T, (p+1) T))")
register("episode", ("episode",), "1", "contact episode index")
register("impact", ("impact",), "1", "wall-force peak (impact) index")
register("time", ("time",), "s", "time")
for _name, _units, _long in (("Gamma", "1", "dimensionless acceleration A (2 pi f)^2 / g"),
                             ("phi", "1", "filling fraction N d / L"),
                             ("N", "1", "number of grains"),
                             ("f", "Hz", "drive frequency")):
    register(_name, (_name,), _units, _long)

# --- per period ---------------------------------------------------------------
register("energy_start", ("period",), "J", "chain energy at the period's start",
         "kinetic plus elastic energy of the grains and their contacts at t = p T")
register("kinetic_energy", ("period",), "J", "period-averaged kinetic energy")
register("elastic_energy", ("period",), "J", "period-averaged elastic energy",
         "energy stored along the loading curve, (2/5) k delta^(5/2) per contact")
register("wall_work", ("period", "wall"), "J", "work done by each wall on the chain in the period")
register("dissipated_energy", ("period",), "J", "energy dissipated in contacts in the period")
register("gravity_work", ("period",), "J", "work done by gravity on the chain in the period",
         "m g times the sum of the grains' displacements; only with effects.gravity, where "
         "energy_start[p+1] - energy_start[p] = sum of wall_work[p] + gravity_work[p] - dissipated_energy[p]")
register("impact_count", ("period", "wall"), "1", "number of impacts (wall-force peaks) in the period")
register("largest_impact_phase", ("period", "wall"), "1",
         "phase within the period of the largest wall-force peak",
         "(t f) mod 1 of the largest peak; NaN in a period without an impact")
register("largest_impact_force", ("period", "wall"), "N", "force of the period's largest wall-force peak")

# --- contact episodes -------------------------------------------------------------
register("episode_contact", ("episode",), "1", "contact index",
         "0: left wall with grain 0; i = 1..N-1: grains i-1 and i; N: grain N-1 with the right wall")
register("episode_start", ("episode",), "s", "time the overlap became positive")
register("episode_end", ("episode",), "s", "time the overlap returned to zero")
register("episode_peak_force", ("episode",), "N", "largest contact force in the episode")
register("episode_peak_time", ("episode",), "s", "time of the largest contact force")
register("episode_entry_speed", ("episode",), "m s-1", "approach speed (overlap rate) at the start")
register("episode_exit_speed", ("episode",), "m s-1", "separation speed (minus the overlap rate) at the end")
register("episode_max_overlap", ("episode",), "m", "largest overlap in the episode")

# --- impacts ----------------------------------------------------------------
register("impact_wall", ("impact",), "1", "wall of the impact (0 left, 1 right)")
register("impact_time", ("impact",), "s", "time of the wall-force peak")
register("impact_force", ("impact",), "N", "wall force at the peak")
register("impact_period", ("impact",), "1", "period index of the impact")
register("impact_phase", ("impact",), "1", "phase of the impact within its period, (t f) mod 1")

# --- trajectories -----------------------------------------------------------
register("x", ("time", "grain"), "m", "grain centre position")
register("v", ("time", "grain"), "m s-1", "grain velocity")
register("wall_position", ("time", "wall"), "m", "wall surface position")
register("wall_force", ("time", "wall"), "N", "force between each wall and its neighbouring grain")

# --- a run's final state; a continued run's start (granpipe.restart) ------------
register("contact", ("contact",), "1", "contact index",
         "0: left wall with grain 0; i = 1..N-1: grains i-1 and i; N: grain N-1 with the right wall")
RUN_STATE_VARIABLES = (
    ("x", ("grain",), "m", "grain centre position"),
    ("v", ("grain",), "m s-1", "grain velocity"),
    ("a", ("grain",), "m s-2", "grain acceleration",
     "contact forces over the grain mass, plus gravity, as the integrator last evaluated them"),
    ("contact_phase", ("contact",), "1", "contact phase",
     "0 open, 1 compression, 2 separation, 3 inside the ramp's band (event integrator)"),
    ("contact_start", ("contact",), "s", "start of the contact's current episode"),
    ("contact_entry_speed", ("contact",), "m s-1", "overlap rate at the start of the current episode"),
    ("contact_peak_force", ("contact",), "N", "largest force of the current episode so far"),
    ("contact_peak_time", ("contact",), "s", "time of the current episode's largest force"),
    ("contact_max_overlap", ("contact",), "m", "largest overlap of the current episode so far"),
    ("detector_tracking", ("wall",), "1", "wall-force peak detector following a rising force (1) or not (0)"),
    ("detector_candidate_force", ("wall",), "N", "force of the peak detector's candidate peak"),
    ("detector_candidate_time", ("wall",), "s", "time of the peak detector's candidate peak"),
    ("detector_valley_force", ("wall",), "N", "lowest wall force since the detector's last peak"),
    ("kinetic_energy", (), "J", "kinetic energy of the grains",
     "the reference integrator's value at its last step, for its trapezoids"),
    ("elastic_energy", (), "J", "elastic energy of the contacts",
     "the reference integrator's value at its last step, for its trapezoids"),
    ("left_wall_power", (), "W", "power of the left wall on the chain",
     "the reference integrator's value at its last step, for its trapezoids"),
    ("right_wall_power", (), "W", "power of the right wall on the chain",
     "the reference integrator's value at its last step, for its trapezoids"),
    ("dissipation_rate", (), "W", "rate of energy dissipation in the contacts",
     "the reference integrator's value at its last step, for its trapezoids"),
    ("next_sample_time", (), "s", "time of the next trajectory sample", "inf: no sample left"),
    ("time", (), "s", "time of the state",
     "the event integrator's clock; the reference integrator's time is steps times dt"),
    ("steps", (), "1", "integrator steps since the start of the first run of the chain of continuations"),
    ("events", (), "1", "contact events since the start of the first run (event integrator)"),
    ("trajectory_window", (), "1", "index of the current trajectory window", "0 once no sample is left"),
    ("period", (), "1", "period index of the state",
     "the state is at the start of this period (unless integration.duration_s ended the run inside the one before)"),
)
"""(name, dims, units, long_name[, description]) of each part of the kernel's
state (granpipe.kernels.layout.KernelState, as granpipe.restart maps it),
registered as ``final_<name>`` (where every run ended) and ``start_<name>``
(where a continued run began)."""
for _prefix, _which in (("final_", "at the end of the run"), ("start_", "at the start of the continued run")):
    for _name, _dims, _units, _long, *_description in RUN_STATE_VARIABLES:
        register(f"{_prefix}{_name}", _dims, _units, f"{_long}, {_which}", *_description)


def cf_attrs(name: str) -> dict[str, str]:
    var = REGISTRY[name]
    attrs = {"units": var.units, "long_name": var.long_name}
    if var.description:
        attrs["description"] = var.description
    return attrs


class Contents:
    """A dataset's variables and attributes without an xarray Dataset: what a
    batch job carries from the kernel to its files (granpipe.batch).

    Making a Dataset merges its variables and builds an index for each
    coordinate: 1.3 ms for a run and 1.9 ms for a summary, a tenth of a
    replica batch's overhead (benchmarks/bench_overhead.py), for indexes that
    nothing in a batch job reads. Offers what the analysis, the checkpoints
    and granpipe.batchfile.pack read of a Dataset (``variables``, ``coords``,
    ``data_vars``, ``attrs``, ``sizes``, ``ds[name]``, ``name in ds``,
    ``drop_vars``); :meth:`to_dataset` is the Dataset itself, variables in
    the same order."""

    __slots__ = ("variables", "coords", "attrs", "sizes")

    def __init__(self, variables: Mapping[str, xr.Variable], coord_names, attrs: Mapping[str, object]):
        coord_names = set(coord_names)
        # a Dataset's order: data variables, then coordinates
        self.variables = {**{n: v for n, v in variables.items() if n not in coord_names},
                          **{n: v for n, v in variables.items() if n in coord_names}}
        self.coords = {n: v for n, v in self.variables.items() if n in coord_names}
        self.attrs = dict(attrs)
        self.sizes = _sizes(self.variables)

    @property
    def data_vars(self) -> dict[str, xr.Variable]:
        return {n: v for n, v in self.variables.items() if n not in self.coords}

    def __contains__(self, name: object) -> bool:
        return name in self.variables

    def __getitem__(self, name: str) -> xr.Variable:
        return self.variables[name]

    def drop_vars(self, names) -> "Contents":
        gone = set(names)
        if gone - set(self.variables):
            raise ValueError(f"These variables cannot be found: {sorted(gone - set(self.variables))}")
        return Contents({n: v for n, v in self.variables.items() if n not in gone},
                        set(self.coords) - gone, self.attrs)

    def to_dataset(self) -> xr.Dataset:
        return xr.Dataset(self.data_vars, coords=self.coords, attrs=self.attrs)


def _sizes(variables: Mapping[str, xr.Variable]) -> dict[str, int]:
    """Each dim's size, refusing two sizes for one dim (as a Dataset does)."""
    sizes: dict[str, int] = {}
    for name, var in variables.items():
        for dim, size in zip(var.dims, var.shape):
            if sizes.setdefault(dim, size) != size:
                raise ValueError(f"variable {name!r}: dim {dim!r} has size {size}, another variable's {sizes[dim]}")
    return sizes


def make_contents(data_vars: Mapping[str, np.ndarray], coords: Mapping[str, np.ndarray],
                  attrs: Mapping[str, object], leading_dims: tuple[str, ...] = ()) -> Contents:
    """The :class:`Contents` whose every variable is registered, has the
    registered dimensions (after ``leading_dims``, for data variables: a
    sweep's Gamma, phi, N, f) and carries CF attributes."""
    def checked(name: str, values, leading: tuple[str, ...]) -> xr.Variable:
        if name not in REGISTRY:
            raise KeyError(f"variable {name!r} is not in the granpipe registry")
        dims = leading + REGISTRY[name].dims
        values = np.asarray(values)
        if values.ndim != len(dims):
            raise ValueError(f"variable {name!r} needs dims {dims}, got shape {values.shape}")
        if values.dtype.kind in "OMm":      # objects, datetimes: xarray's own conversion
            return xr.Variable(dims, values, attrs=cf_attrs(name))
        # numbers, bools and text as they are: xarray would take them unchanged, at 2.5x the cost
        return xr.Variable(dims, values, attrs=cf_attrs(name), fastpath=True)

    variables = {name: checked(name, values, leading_dims) for name, values in data_vars.items()}
    variables.update({name: checked(name, values, ()) for name, values in coords.items()})
    return Contents(variables, coords, {"Conventions": "CF-1.10", "granpipe_version": __version__, **attrs})


def make_dataset(data_vars: Mapping[str, np.ndarray], coords: Mapping[str, np.ndarray],
                 attrs: Mapping[str, object], leading_dims: tuple[str, ...] = ()) -> xr.Dataset:
    """:func:`make_contents` as a Dataset."""
    return make_contents(data_vars, coords, attrs, leading_dims).to_dataset()


# --- analysis (granpipe.analysis) ---------------------------------------------
# Per-run summaries; a sweep (granpipe.analysis.aggregate) holds the same
# variables with the dims (Gamma, phi, N, f) prepended.
register("state", ("state",), "1", "detected state index, in time order")
register("segment", ("segment",), "1", "change-point segment index, in time order")
register("contact_kind", ("contact_kind",), "1", "contact kind (grain_wall or grain_grain)")

_WINDOW = "over the analysis window"
_ENERGY_WINDOW = "over the energy window"
for _prefix, _dims, _where in (("", (), _WINDOW), ("state_", ("state",), "over the state"),
                               ("segment_", ("segment",), "over the segment")):
    register(f"{_prefix}n_resonant", _dims, "1", "number of grains in resonance",
             f"{_where}" + ("" if not _prefix else "; -1 for the start-up transient")
             + " (see granpipe.analysis.modes)")
    register(f"{_prefix}impact_count_mode", _dims + ("wall",), "1",
             "most frequent number of impacts per period", _where)
    register(f"{_prefix}impact_count_regularity", _dims + ("wall",), "1",
             "fraction of periods with the most frequent impact count", _where)
    register(f"{_prefix}impact_phase_resultant", _dims + ("wall",), "1",
             "resultant length of the largest-impact phases", f"{_where}; 1 locked, ~0 disordered")
for _prefix, _dims, _where in (("", (), _WINDOW), ("state_", ("state",), "over the state")):
    register(f"{_prefix}mode", _dims, "1", "resonant mode (NRM, PRM or CRM)",
             f"{_where}; 'transient' for the start-up transient")
    register(f"{_prefix}mean_impact_phase", _dims + ("wall",), "1",
             "circular mean phase of the period's largest impact", f"{_where}; in [0, 1)")
_energy_where = {"": _ENERGY_WINDOW, "state_": "over the state"}
for _prefix, _dims in (("", ()), ("state_", ("state",))):
    _w = _energy_where[_prefix]
    register(f"{_prefix}mean_kinetic_energy", _dims, "J", "time-averaged kinetic energy", _w)
    register(f"{_prefix}mean_elastic_energy", _dims, "J", "time-averaged elastic energy", _w)
    register(f"{_prefix}E_t", _dims, "J", "time-averaged chain energy (kinetic plus elastic)", _w)
    register(f"{_prefix}E_t_over_N2", _dims, "J", "E_t / N^2", _w)
    register(f"{_prefix}master_energy", _dims, "J", "master-equation energy n m v_g^2 / 2 at the measured n",
             f"{_w}; NaN for the transient")
    register(f"{_prefix}E_t_over_nE1", _dims, "1", "E_t / (n E_1), E_1 the master-equation energy for n = 1",
             f"{_w}; NaN for n = 0")
for _prefix, _dims, _where in (("", (), _WINDOW), ("state_", ("state",), "over the state")):
    register(f"{_prefix}n_resonant_count", _dims, "1", "number of grains in resonance by the count rule",
             f"{_where}; both walls phase-locked with regular counts: the smaller count mode, else 0; "
             "beside n_resonant for comparison (granpipe.analysis.modes)")
    register(f"{_prefix}rules_agree", _dims, "1", "the energy rule and the count rule give the same n",
             _where)
    register(f"{_prefix}energy_level", _dims, "1", "E_t / E_1: mean chain energy over the energy of one "
             "resonant grain", f"{_where}; the rule's n is its rounding where both walls are locked")
    register(f"{_prefix}impact_presence", _dims + ("wall",), "1",
             "fraction of periods with at least one impact at the wall", _where)
register("final_state_n_resonant_count", (), "1", "the count rule's n of the state the window ended in",
         "-1 for the transient")
register("final_state_rules_agree", (), "1", "the energy and count rules agree on the final state's n")
register("mode_index", (), "1", "resonant mode index", "0 NRM, 1 PRM, 2 CRM")
register("mean_impact_count", ("wall",), "1", "mean number of impacts per period", _WINDOW)
register("impact_phase_lag", ("wall",), "1", "mean impact phase after the wall's outermost position",
         "in [-0.5, 0.5); the outermost positions are at phase 3/4 (left) and 1/4 (right)")
register("phase_locked", ("wall",), "1", "impacts at the wall lock to the drive",
         "see granpipe.analysis.modes for the test")
register("master_energy_n1", (), "J", "E_1, the master-equation energy for n = 1")
register("transient_end_period", (), "1", "first period after the detected start-up transient")
register("n_states", (), "1", "number of detected states, the transient included")
register("n_switches", (), "1", "number of switches between steady states")
register("window_spans_switch", (), "1", "the analysis window overlaps more than one state")
register("energy_window_spans_switch", (), "1", "the energy window overlaps more than one state")
register("window_final_state", (), "1", "state holding the last period of the analysis window")
register("final_state_n_resonant", (), "1", "n of the state the analysis window ended in")
register("final_state_mode", (), "1", "mode of the state the analysis window ended in")
_FINAL = "over the whole state holding the analysis window's last period"
register("final_state_mode_index", (), "1", "mode index of the state the analysis window ended in",
         "0 NRM, 1 PRM, 2 CRM; -1 for the start-up transient")
register("final_state_start", (), "1", "first period of the state the analysis window ended in")
register("final_state_end", (), "1", "period after the last of the state the analysis window ended in")
register("final_state_mean_impact_phase", ("wall",), "1",
         "circular mean phase of the period's largest impact, final state", f"{_FINAL}; in [0, 1)")
register("final_state_impact_phase_resultant", ("wall",), "1",
         "resultant length of the largest-impact phases, final state", f"{_FINAL}; 1 locked, ~0 disordered")
register("final_state_impact_phase_lag", ("wall",), "1",
         "mean impact phase after the wall's outermost position, final state", f"{_FINAL}; in [-0.5, 0.5)")
register("final_state_E_t", (), "J", "time-averaged chain energy (kinetic plus elastic), final state", _FINAL)
register("final_state_E_t_over_N2", (), "J", "E_t / N^2, final state", _FINAL)
register("final_state_master_energy", (), "J", "master-equation energy n m v_g^2 / 2 at the final state's n",
         f"{_FINAL}; NaN for the transient")
register("final_state_E_t_over_nE1", (), "1", "E_t / (n E_1) of the final state",
         f"{_FINAL}; NaN for n <= 0")
register("state_start", ("state",), "1", "first period of the state")
register("state_end", ("state",), "1", "period after the state's last")
register("state_is_transient", ("state",), "1", "the state is the start-up transient")
register("segment_start", ("segment",), "1", "first period of the segment")
register("segment_end", ("segment",), "1", "period after the segment's last")
register("segment_state", ("segment",), "1", "state the segment belongs to")
register("contact_episodes", ("contact_kind",), "1", "contact episodes with a positive entry speed",
         "starting in the analysis window; NaN (as all contact_*) for a run without recorded episodes")
register("contact_entry_speed", ("contact_kind",), "m s-1", "median entry speed of the contacts")
register("contact_duration_T", ("contact_kind",), "1", "median measured contact duration in periods T")
register("contact_duration_theory_T", ("contact_kind",), "1",
         "median closed-form contact duration with eta_sep, in periods T",
         "tau_el (1 + eta_sep^(-1/2)) / 2 at each episode's entry speed")
register("contact_duration_elastic_T", ("contact_kind",), "1",
         "median elastic Hertz duration tau_gw or tau_gg in periods T", "at each episode's entry speed")
register("contact_duration_ratio", ("contact_kind",), "1", "median of measured over closed-form duration")
for _name, _long in (("phase_fit_intercept", "intercept of the collision phase against Gamma"),
                     ("phase_fit_slope", "slope of the collision phase against Gamma"),
                     ("phase_fit_intercept_stderr", "standard error of the phase-fit intercept"),
                     ("phase_fit_slope_stderr", "standard error of the phase-fit slope"),
                     ("phase_fit_points", "sweep points in the phase fit"),
                     ("phase_fit_Gamma_min", "smallest Gamma in the phase fit"),
                     ("phase_fit_Gamma_max", "largest Gamma in the phase fit")):
    register(_name, ("phi", "N", "f", "wall"), "1", _long)

# --- accuracy-cost ladders (granpipe.accuracy, SPEC Fig. 8) -------------------
register("collision_setting", ("collision_setting",), "1", "integrator setting of the collision ladder")
register("collision_case", ("collision_case",), "1", "single-collision case: partner, speed, wall speed")
register("steady_setting", ("steady_setting",), "1", "integrator setting of the steady-state ladder")
for _ladder in ("collision", "steady"):
    _dim = (f"{_ladder}_setting",)
    register(f"{_ladder}_integrator", _dim, "1", "integrator (verlet or event)")
    register(f"{_ladder}_dt", _dim, "s", "Verlet step (NaN for the event integrator)")
    register(f"{_ladder}_contact_steps", _dim, "1",
             "event integrator's steps per contact duration (-1 for Verlet)")
_collision = ("collision_setting", "collision_case")
register("collision_duration_error", _collision, "1", "relative error of the contact duration",
         "against the closed-form Hertz duration with eta_sep")
register("collision_restitution_error", _collision, "1", "relative error of the velocity restitution",
         "against sqrt(eta_sep)")
register("collision_overlap_error", _collision, "1", "relative error of the peak overlap",
         "against (5 mu v^2 / (4 k))^(2/5)")
register("collision_wall_clock", _collision, "s", "wall time of the single-collision run")
register("steady_outcome", ("steady_outcome",), "1", "state label (granpipe.analysis.states), or unresolved")
register("steady_periods", ("steady_setting",), "1", "periods simulated in each run of the setting")
register("steady_replicas", ("steady_setting",), "1", "starts run for the setting",
         "seeded random starts, replica 0 the paper's (granpipe.starts)")
register("steady_shared_states", ("steady_setting",), "1", "states that both the setting and the reference visit")
for _name, _long in (("energy_error", "largest relative error of the mean E_t of a shared state"),
                     ("phase_error", "largest error of the mean largest-impact phase of a shared state"),
                     ("fraction_distance", "total-variation distance between the state fractions")):
    _desc = "against the fine event reference over the same starts"
    register(f"steady_{_name}", ("steady_setting",), "1", _long, _desc)
    register(f"steady_{_name}_low", ("steady_setting",), "1", f"{_long}: lower end of the 95 % interval",
             "bootstrap over the replicas of the setting and of the reference")
    register(f"steady_{_name}_high", ("steady_setting",), "1", f"{_long}: upper end of the 95 % interval",
             "bootstrap over the replicas of the setting and of the reference")
register("steady_fraction_distance_null", ("steady_setting",), "1",
         "fraction distance that the setting's number of starts cannot resolve",
         "95th percentile over resamples of the reference's own starts, as many as the setting ran")
register("steady_fraction", ("steady_setting", "steady_outcome"), "1", "fraction of the starts ending in each state",
         "the unresolved share last")
register("steady_wall_clock", ("steady_setting",), "s", "mean wall time of a run of the setting")

# --- coexisting states (granpipe.analysis.states) -----------------------------
_SWEEP = ("Gamma", "phi", "N", "f")
register("attractor", ("attractor",), "1", "state label: n and the impact counts per period at each wall",
         "'disordered' for n = 0; 'n3 3|3': three resonant grains, three impacts a period at each "
         "wall ('~' where that count is irregular); the key that matches states across points")
register("replica", ("replica",), "1", "replica index (0: the paper's start, r > 0: a seeded random start)")
register("direction", ("direction",), "1", "continuation sweep direction (up: Gamma rising; down: falling)")
register("attractor_n_resonant", ("attractor",), "1", "number of grains in resonance of the state")
register("attractor_count", _SWEEP + ("attractor",), "1", "replicas that end in the state")
register("attractor_fraction", _SWEEP + ("attractor",), "1", "fraction of the replicas that end in the state",
         "the basin fraction under the replicas' start distribution (granpipe.starts)")
register("attractor_fraction_low", _SWEEP + ("attractor",), "1", "lower end of the fraction's 95 % interval",
         "Wilson score interval")
register("attractor_fraction_high", _SWEEP + ("attractor",), "1", "upper end of the fraction's 95 % interval",
         "Wilson score interval")
register("attractor_found", _SWEEP + ("attractor",), "1", "the state was found at the point",
         "by a replica, a seed from a neighbour's state or a continuation step (1), or not (0)")
register("attractor_E_t", _SWEEP + ("attractor",), "J", "mean E_t of the runs that end in the state")
register("attractor_E_t_over_nE1", _SWEEP + ("attractor",), "1", "mean E_t / (n E_1) of those runs",
         "NaN for the disordered state")
register("attractor_mean_impact_phase", _SWEEP + ("attractor", "wall"), "1",
         "circular mean of those runs' mean largest-impact phases", "in [0, 1)")
register("replicas", _SWEEP, "1", "replicas simulated at the point")
register("unresolved_count", _SWEEP, "1", "replicas still unresolved at the end of the run",
         "in their start-up transient, or in a final state shorter than min_state_periods")
register("unresolved_fraction", _SWEEP, "1", "fraction of the replicas unresolved at the end")
register("states_found", _SWEEP, "1", "distinct states found at the point")
register("coexistence", _SWEEP, "1", "more than one state found at the point (1) or not (0)")
register("most_probable_attractor", _SWEEP, "1", "index of the state that most replicas end in",
         "-1 where no replica is resolved")
register("replica_attractor", _SWEEP + ("replica",), "1", "index of the state each replica ends in",
         "-1: unresolved, or no such replica at the point")
register("replica_E_t", _SWEEP + ("replica",), "J", "E_t of the state each replica ends in")
register("replica_n_resonant_count", _SWEEP + ("replica",), "1",
         "the count rule's n of the state each replica ends in", "-1: unresolved (granpipe.analysis.modes)")
register("rules_disagree", _SWEEP, "1", "resolved replicas whose n differs between the energy and the count rule")
_BRANCH = ("direction",) + _SWEEP
register("branch_attractor", _BRANCH, "1", "index of the state a continuation step ends in",
         "-1: unresolved, or no step at the point")
register("branch_n_resonant", _BRANCH, "1", "n of the state a continuation step ends in")
register("branch_E_t", _BRANCH, "J", "E_t of the state a continuation step ends in")
register("branch_E_t_over_nE1", _BRANCH, "1", "E_t / (n E_1) of the state a continuation step ends in")
register("branch_mean_impact_phase", _BRANCH + ("wall",), "1",
         "mean largest-impact phase of the state a continuation step ends in", "in [0, 1)")


# --- occupation and residence (granpipe.analysis.occupation) ---------------------
register("level", ("level",), "1", "resonance level n", "0: disordered (NRM, no grain in resonance)")
register("level_to", ("level_to",), "1", "resonance level switched to")
register("snapshot_period", ("snapshot_period",), "1", "period at which the runs' states are counted")
register("continuation_dwell", ("continuation_dwell",), "1", "periods a continuation step lasts")
register("sweep_start", ("sweep_start",), "1", "the start of a pair of continuation sweeps",
         "sweep k starts from replica k's start at its first Gamma (0: the paper's start)")
register("loop_width", ("continuation_dwell", "phi", "N", "f", "level"), "1",
         "width in Gamma of the hysteresis loop of the level",
         "the Gamma where the up sweep first reaches the level minus the lowest Gamma the down "
         "sweep keeps it to; NaN where a sweep never reaches it")
register("loop_area", ("continuation_dwell", "phi", "N", "f"), "1",
         "area of the hysteresis loop, integral of (n_down - n_up) d Gamma")
# (name, dims at a point, units, long_name, description): the occupation dataset's
# variables on the sweep grid, and its onsets on (phi, N, f);
# granpipe.analysis.occupation allocates its arrays from these tables.
OCCUPATION_POINT_VARIABLES = (
    ("occupation", ("level",), "1", "fraction of the analysed time in the level",
     "pooled over the point's runs after skip_periods; level 0: disordered (no grain in resonance)"),
    ("occupation_low", ("level",), "1", "lower end of the occupation's 95 % interval",
     "block bootstrap over runs and time (granpipe.analysis.occupation)"),
    ("occupation_high", ("level",), "1", "upper end of the occupation's 95 % interval",
     "block bootstrap over runs and time (granpipe.analysis.occupation)"),
    ("occupation_cumulative_low", ("level",), "1", "lower end of the 95 % interval of the summed "
     "occupation of levels 0..level", "the bands of a stacked plot"),
    ("occupation_cumulative_high", ("level",), "1", "upper end of the 95 % interval of the summed "
     "occupation of levels 0..level", "the bands of a stacked plot"),
    ("unresolved_time_fraction", (), "1", "fraction of the analysed time in no level",
     "locked blocks between two plateaus: mostly those that straddle a switch"),
    ("mean_level", (), "1", "time-averaged n over the resolved time"),
    ("mean_level_low", (), "1", "lower end of the mean level's 95 % interval",
     "percentile of the mean level of the occupation's bootstrap replicates"),
    ("mean_level_high", (), "1", "upper end of the mean level's 95 % interval",
     "percentile of the mean level of the occupation's bootstrap replicates"),
    ("time_in_level", ("level",), "1", "periods spent in the level, all runs together"),
    ("level_exits", ("level",), "1", "switches out of the level seen"),
    ("level_spans", ("level",), "1", "dwells (spans) in the level seen, censored ones included"),
    ("residence_time", ("level",), "1", "mean residence time in the level [periods]",
     "exponential maximum likelihood with censoring: time in the level / exits seen; inf with no exit"),
    ("residence_time_low", ("level",), "1", "lower end of the residence time's 95 % interval [periods]",
     "exact Poisson (Garwood) interval on the exit count"),
    ("residence_time_high", ("level",), "1", "upper end of the residence time's 95 % interval [periods]",
     "exact Poisson (Garwood) interval on the exit count; inf with no exit"),
    ("residence_time_lower_bound", ("level",), "1", "one-sided 95 % lower bound on the residence "
     "time [periods]", "time in the level / q(exits + 1, 0.95); T / ln 20 with no exit"),
    ("residence_time_km_median", ("level",), "1", "Kaplan-Meier median dwell in the level [periods]",
     "NaN where the survival stays above 1/2"),
    ("transition_count", ("level", "level_to"), "1", "switches from the level to level_to"),
    ("switches", (), "1", "switches seen in all runs of the point"),
    ("switch_rate", (), "1", "switches per 1000 periods", "switches / analysed periods x 1000"),
    ("no_switch", (), "1", "no run of the point switched (1) or some did (0)",
     "then residence_time_lower_bound is what the data say of each occupied level's lifetime"),
    ("runs", (), "1", "runs at the point"),
    ("analysed_periods", (), "1", "periods analysed at the point, all runs together"),
    ("run_periods", (), "1", "periods of the longest run at the point"),
    ("bootstrap_block_periods", (), "1", "length of the bootstrap's time blocks [periods]"),
    ("snapshot_fraction", ("snapshot_period", "level"), "1",
     "fraction of the runs in each level at the period",
     "over the runs whose level is resolved there; the paper's protocol counts at period 1000"),
    ("snapshot_runs", ("snapshot_period",), "1", "runs whose level is resolved at the period",
     "the denominator of snapshot_fraction (its binomial interval)"),
    ("snapshot_distance", ("snapshot_period",), "1",
     "total-variation distance between the runs' fractions at the period and the occupation",
     "occupation renormalised over the resolved time; compare with snapshot_noise"),
    ("snapshot_noise", (), "1", "the distance that as many runs drawn from the occupation itself reach",
     "a snapshot closer than this to the occupation cannot be told from it"),
    ("paper_protocol_level", (), "1", "level of the point's first run at period 1000",
     "the paper's protocol when the runs are given in replica order (replica 0: the paper's start); "
     "-1: unresolved there, or the run is shorter"),
)
OCCUPATION_ONSET_VARIABLES = (
    ("onset_Gamma", ("level",), "1", "Gamma where the level's occupation first exceeds the level below's",
     "linear interpolation between grid points; -inf: already at the grid's first Gamma; NaN for "
     "level 0 and where it never does"),
    ("onset_Gamma_low", ("level",), "1", "lower end of the onset's 95 % interval",
     "percentiles of the onsets of the bootstrap replicates"),
    ("onset_Gamma_high", ("level",), "1", "upper end of the onset's 95 % interval",
     "percentiles of the onsets of the bootstrap replicates"),
)
for _name, _dims, _units, _long, *_desc in OCCUPATION_POINT_VARIABLES:
    register(_name, _SWEEP + _dims, _units, _long, *_desc)
for _name, _dims, _units, _long, *_desc in OCCUPATION_ONSET_VARIABLES:
    register(_name, ("phi", "N", "f") + _dims, _units, _long, *_desc)
