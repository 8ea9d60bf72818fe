"""What a scene is: one simulation, described as frozen, validated data.

A scene is built from a nested mapping (YAML or dict), validated once, and
serialised into the attributes of every output, so that a file alone says how
it was made. Unknown keys are rejected; every error names the parameter and
its allowed range before any work is done.

Sections and their keys (units in the key names):

=============  ==============================================================
grains         N, diameter_m, density_kg_m3, youngs_modulus_Pa, poisson_ratio
tube           phi (filling fraction N d / L) or length_m
drive          Gamma (A (2 pi f)^2 / g) or amplitude_m; frequency_Hz
contact        eta_sep (energy returned / stored, 1 = elastic),
               switch (ramp | hysteresis), switch_width_m_s,
               reload_speed_m_s (see :class:`Contact`)
effects        dissipation, wall_motion, gravity, gravity_m_s2
integration    integrator (verlet | event), dt_s, contact_steps,
               closed_form_pairs, periods, transient_periods,
               max_overlap_fraction, min_steps_per_contact
observables    energy, impacts, episodes, trajectory_windows,
               trajectory_interval_s, peak_drop_ratio, *_capacity
initial        positions_m, velocities_m_s (default: the paper's state)
=============  ==============================================================
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import yaml

INTEGRATORS = ("verlet", "event")
SWITCH_RULES = ("ramp", "hysteresis")


class SceneError(ValueError):
    """A scene parameter is missing, malformed or out of its allowed range."""


def _fail(path: str, value: Any, allowed: str) -> None:
    raise SceneError(f"{path} = {value!r}: {allowed}")


def _number(path: str, value: Any, allowed: str = "") -> float:
    """A finite number; ``allowed`` (e.g. "> 0") completes a type error's range."""
    what = f"must be a finite number {allowed}".rstrip()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, value, what)
    value = float(value)
    if not math.isfinite(value):
        _fail(path, value, what)
    return value


def _positive(path: str, value: Any) -> float:
    value = _number(path, value, "> 0")
    if value <= 0:
        _fail(path, value, "must be > 0")
    return value


def _non_negative(path: str, value: Any) -> float:
    value = _number(path, value, ">= 0")
    if value < 0:
        _fail(path, value, "must be >= 0")
    return value


def _integer(path: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            _fail(path, value, f"must be an integer >= {minimum}")
    if value < minimum:
        _fail(path, value, f"must be an integer >= {minimum}")
    return value


def _flag(path: str, value: Any) -> bool:
    if not isinstance(value, bool):
        _fail(path, value, "must be true or false")
    return value


def _open_unit(path: str, value: Any) -> float:
    value = _number(path, value, "in the open interval (0, 1)")
    if not 0.0 < value < 1.0:
        _fail(path, value, "must lie in the open interval (0, 1)")
    return value


@dataclass(frozen=True)
class Grains:
    """Identical spheres [SI units]. Per-grain values can replace scalars later."""

    N: int = 5
    diameter_m: float = 5.0e-3
    density_kg_m3: float = 7800.0
    youngs_modulus_Pa: float = 1.0e10
    poisson_ratio: float = 0.3

    def __post_init__(self) -> None:
        _integer("grains.N", self.N, 1)
        _positive("grains.diameter_m", self.diameter_m)
        _positive("grains.density_kg_m3", self.density_kg_m3)
        _positive("grains.youngs_modulus_Pa", self.youngs_modulus_Pa)
        nu = _number("grains.poisson_ratio", self.poisson_ratio, "in (-1, 0.5)")
        if not -1.0 < nu < 0.5:
            _fail("grains.poisson_ratio", nu, "must lie in (-1, 0.5)")


@dataclass(frozen=True)
class Tube:
    """The tube, by filling fraction phi = N d / L or by its length L [m]."""

    phi: float | None = 0.5
    length_m: float | None = None

    def __post_init__(self) -> None:
        if (self.phi is None) == (self.length_m is None):
            _fail("tube", {"phi": self.phi, "length_m": self.length_m},
                  "give exactly one of phi and length_m")
        if self.phi is not None:
            _open_unit("tube.phi", self.phi)
        else:
            _positive("tube.length_m", self.length_m)


@dataclass(frozen=True)
class Drive:
    """Both walls vibrate in phase: x_wall(t) = x_wall(0) + A sin(2 pi f t)."""

    Gamma: float | None = 20.0
    amplitude_m: float | None = None
    frequency_Hz: float = 50.0

    def __post_init__(self) -> None:
        if (self.Gamma is None) == (self.amplitude_m is None):
            _fail("drive", {"Gamma": self.Gamma, "amplitude_m": self.amplitude_m},
                  "give exactly one of Gamma and amplitude_m")
        if self.Gamma is not None:
            _non_negative("drive.Gamma", self.Gamma)
        else:
            _non_negative("drive.amplitude_m", self.amplitude_m)
        _positive("drive.frequency_Hz", self.frequency_Hz)


@dataclass(frozen=True)
class Contact:
    """Hertz normal contact with asymmetric dissipation.

    F = eta k delta^(3/2), eta = 1 while the overlap grows, eta_sep while it
    shrinks. How eta passes from one to the other is ``switch``:

    ``"ramp"`` (default): eta is a continuous, symmetric function of the
    overlap rate r over a band of width w = ``switch_width_m_s``,
    eta(r) = (1 + eta_sep)/2 + (1 - eta_sep)/2 clip(2 r / w, -1, 1).
    Why: the exact law switches discontinuously at r = 0, and in persistent
    contacts (the paper's touching start, jammed chains) neighbours hold r
    near zero, so any discrete switching decision (a sign test chatters; the
    hysteresis below still decides per step) depends on the step, and early
    trajectories do not converge as dt shrinks
    (tests/test_hard_cases.py::test_touching_start_converges forced this:
    Verlet successive-difference ratios ~1 with the hysteresis, ~2 with the
    ramp at w = 1e-3 m/s). The band must be resolved by the step (w = 3e-4
    m/s stalls at dt >= 5 ns in Verlet). Cost in one isolated collision at
    approach speed v: the symmetric ramp leaves the impulse unchanged at first
    order in w / v and returns more energy, a kinetic-energy ratio
    eta_sep + C (w / v)^2 + O((w / v)^4), C = (1 - eta_sep)/4 + eta_sep J / 2,
    J = 2/b - (a/b^2) ln(1/eta_sep), a = (1 + eta_sep)/2, b = (1 - eta_sep)/2,
    i.e. C = (1 - eta_sep)/12 to first order in 1 - eta_sep (8.35e-3 at
    eta_sep = 0.9; 8e-8 relative at v = 1 m/s, w = 1e-3 m/s); the duration
    changes by (mu w / 2 F_max) [2 ln(1/eta_sep)/(1 - eta_sep) - 1 - 1/eta_sep]
    (first order in w but of second order in 1 - eta_sep: -1.9e-3 mu w / F_max
    at 0.9) plus O((w / v)^2)
    (tests/test_hard_cases.py::test_ramp_collision_energy_ratio).
    ``switch_width_m_s = 0`` is the exact discontinuous sign switch, the
    paper's law, right for isolated collisions (:func:`granpipe.collide.collide`
    uses it by default); the event integrator locates it exactly at r = 0
    (its return to compression, which an isolated collision never makes,
    waits for r > ``reload_speed_m_s``, so a contact held at r = 0 cannot
    switch endlessly; verlet's is the plain sign test of the half-step rate).
    Do not use width 0 for chains.

    ``"hysteresis"`` (the earlier rule): a per-contact state; compression turns into separation
    when r first falls below zero, and back only once r exceeds
    ``reload_speed_m_s``. Does not chatter, but its decisions depend on the
    step: the touching start does not converge as dt shrinks.
    """

    eta_sep: float = 0.9
    switch: str = "ramp"
    switch_width_m_s: float = 1.0e-3
    reload_speed_m_s: float = 1.0e-4

    def __post_init__(self) -> None:
        eta = _number("contact.eta_sep", self.eta_sep, "in (0, 1]")
        if not 0.0 < eta <= 1.0:
            _fail("contact.eta_sep", eta, "must lie in (0, 1]")
        if self.switch not in SWITCH_RULES:
            _fail("contact.switch", self.switch, f"must be one of {', '.join(SWITCH_RULES)}")
        _non_negative("contact.switch_width_m_s", self.switch_width_m_s)
        _non_negative("contact.reload_speed_m_s", self.reload_speed_m_s)


@dataclass(frozen=True)
class Effects:
    """Which physics is on; a disabled effect is compiled out of the kernel."""

    dissipation: bool = True
    wall_motion: bool = True
    gravity: bool = False
    gravity_m_s2: float = -9.81

    def __post_init__(self) -> None:
        for name in ("dissipation", "wall_motion", "gravity"):
            _flag(f"effects.{name}", getattr(self, name))
        _number("effects.gravity_m_s2", self.gravity_m_s2)


@dataclass(frozen=True)
class Integration:
    """Integrator and its settings.

    ``dt_s`` is the fixed step of ``verlet``; ``contact_steps`` is the number of
    steps per closed-form contact duration that ``event`` resolves a contact
    with (the default 32 keeps single collisions within 1e-6 of closed form,
    128 within 1e-8: granpipe.accuracy.collision_ladder); ``closed_form_pairs`` lets it resolve an isolated grain-grain contact
    in closed form instead (false: every contact is integrated).
    ``duration_s`` (default: ``periods`` whole periods) ends a run
    inside its last period, for single collisions. ``transient_periods`` are simulated without recording episodes,
    impacts or trajectories (per-period energies are always recorded).
    """

    integrator: str = "event"
    dt_s: float = 1.0e-8
    contact_steps: int = 32
    closed_form_pairs: bool = True
    periods: int = 1000
    duration_s: float | None = None
    transient_periods: int = 0
    max_overlap_fraction: float = 0.05
    min_steps_per_contact: int = 50

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            _fail("integration.integrator", self.integrator,
                  f"must be one of {', '.join(INTEGRATORS)}")
        _positive("integration.dt_s", self.dt_s)
        _integer("integration.contact_steps", self.contact_steps, 8)
        _flag("integration.closed_form_pairs", self.closed_form_pairs)
        _integer("integration.periods", self.periods, 1)
        _integer("integration.transient_periods", self.transient_periods, 0)
        if self.duration_s is not None:
            _positive("integration.duration_s", self.duration_s)
        if self.transient_periods >= self.periods:
            _fail("integration.transient_periods", self.transient_periods,
                  f"must be < integration.periods = {self.periods}")
        frac = _number("integration.max_overlap_fraction", self.max_overlap_fraction, "in (0, 0.5)")
        if not 0.0 < frac < 0.5:
            _fail("integration.max_overlap_fraction", frac, "must lie in (0, 0.5)")
        _integer("integration.min_steps_per_contact", self.min_steps_per_contact, 1)


@dataclass(frozen=True)
class Observables:
    """Which recordings the kernel makes; an unrequested one costs nothing.

    ``trajectory_windows`` are [first, last) period pairs; samples are taken
    every ``trajectory_interval_s`` inside them. An impact is a wall-force
    peak that the force falls below ``peak_drop_ratio`` times on both sides
    (see :mod:`granpipe.kernels.recorders`). Capacities bound the buffers;
    a full buffer stops the run with an error, never drops data.
    """

    energy: bool = True
    impacts: bool = True
    episodes: bool = True
    trajectory_windows: tuple[tuple[float, float], ...] = ()
    trajectory_interval_s: float = 1.0e-4
    peak_drop_ratio: float = 0.5
    episodes_per_period: int = 400
    impacts_per_period: int = 100
    trajectory_capacity: int = 2_000_000

    def __post_init__(self) -> None:
        for name in ("energy", "impacts", "episodes"):
            _flag(f"observables.{name}", getattr(self, name))
        windows = self.trajectory_windows
        if not isinstance(windows, (list, tuple)):
            _fail("observables.trajectory_windows", windows,
                  "must be a list of [first, last) period pairs")
        clean = []
        for i, w in enumerate(windows):
            path = f"observables.trajectory_windows[{i}]"
            if not isinstance(w, (list, tuple)) or len(w) != 2:
                _fail(path, w, "must be a pair [first, last) of periods")
            a, b = _non_negative(path, w[0]), _non_negative(path, w[1])
            if b <= a:
                _fail(path, w, "needs first < last")
            clean.append((a, b))
        object.__setattr__(self, "trajectory_windows", tuple(clean))
        _positive("observables.trajectory_interval_s", self.trajectory_interval_s)
        _open_unit("observables.peak_drop_ratio", self.peak_drop_ratio)
        _integer("observables.episodes_per_period", self.episodes_per_period, 1)
        _integer("observables.impacts_per_period", self.impacts_per_period, 1)
        _integer("observables.trajectory_capacity", self.trajectory_capacity, 1)

    @property
    def trajectory(self) -> bool:
        return bool(self.trajectory_windows)


@dataclass(frozen=True)
class Initial:
    """Initial state; None means the paper's: at rest, each grain barely
    touching the next, the leftmost barely touching the left wall."""

    positions_m: tuple[float, ...] | None = None
    velocities_m_s: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("positions_m", "velocities_m_s"):
            value = getattr(self, name)
            if value is None:
                continue
            if not isinstance(value, (list, tuple)):
                _fail(f"initial.{name}", value, "must be a list of numbers, one per grain")
            clean = tuple(_number(f"initial.{name}[{i}]", x) for i, x in enumerate(value))
            object.__setattr__(self, name, clean)


SECTIONS = {
    "grains": Grains,
    "tube": Tube,
    "drive": Drive,
    "contact": Contact,
    "effects": Effects,
    "integration": Integration,
    "observables": Observables,
    "initial": Initial,
}


@dataclass(frozen=True)
class Scene:
    """One simulation, complete: nothing downstream adds hidden defaults."""

    grains: Grains = field(default_factory=Grains)
    tube: Tube = field(default_factory=Tube)
    drive: Drive = field(default_factory=Drive)
    contact: Contact = field(default_factory=Contact)
    effects: Effects = field(default_factory=Effects)
    integration: Integration = field(default_factory=Integration)
    observables: Observables = field(default_factory=Observables)
    initial: Initial = field(default_factory=Initial)

    def __post_init__(self) -> None:
        n = self.grains.N
        for name in ("positions_m", "velocities_m_s"):
            value = getattr(self.initial, name)
            if value is not None and len(value) != n:
                _fail(f"initial.{name}", list(value), f"needs one value per grain (N = {n})")
        for i, (a, b) in enumerate(self.observables.trajectory_windows):
            if b > self.integration.periods:
                _fail(f"observables.trajectory_windows[{i}]", [a, b],
                      f"must end within the run (integration.periods = {self.integration.periods})")
        integ = self.integration
        run_s = integ.periods / self.drive.frequency_Hz
        if integ.duration_s is not None and integ.duration_s > run_s * (1 + 1e-12):
            _fail("integration.duration_s", integ.duration_s,
                  f"must be <= integration.periods / f = {run_s:g} s")
        # Geometry checks that need several sections at once.
        from granpipe import physics

        if self.tube.length_m is not None and self.tube.length_m <= n * self.grains.diameter_m:
            _fail("tube.length_m", self.tube.length_m,
                  f"must exceed N d = {n * self.grains.diameter_m:g} m")
        if self.initial.positions_m is not None:
            physics.check_initial_positions(self)
        # The step guard belongs to validation, so that a scene that cannot run
        # fails where it is made (a Snakemake config at parse time), not in a job.
        physics.check_resolvable(self)

    # -- construction -------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> "Scene":
        data = {} if data is None else data
        if not isinstance(data, Mapping):
            _fail("scene", data, "must be a mapping of sections")
        unknown = set(data) - set(SECTIONS)
        if unknown:
            _fail("scene", sorted(unknown), f"unknown section; allowed: {', '.join(SECTIONS)}")
        parts = {}
        for name, section in SECTIONS.items():
            values = data.get(name) or {}
            if not isinstance(values, Mapping):
                _fail(name, values, "must be a mapping")
            allowed = {f.name for f in fields(section)}
            unknown = set(values) - allowed
            if unknown:
                _fail(f"{name}.{sorted(unknown)[0]}", values[sorted(unknown)[0]],
                      f"unknown key; allowed: {', '.join(sorted(allowed))}")
            values = dict(values)
            # Giving one of an either/or pair clears the default of the other.
            if name == "tube" and "length_m" in values and "phi" not in values:
                values["phi"] = None
            if name == "drive" and "amplitude_m" in values and "Gamma" not in values:
                values["Gamma"] = None
            try:
                parts[name] = section(**values)
            except TypeError as err:
                raise SceneError(f"{name}: {err}") from None
        return cls(**parts)

    @classmethod
    def from_yaml(cls, path: str | Path) -> "Scene":
        text = Path(path).read_text()
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise SceneError(f"scene file {path}: not valid YAML ({err})") from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    def replace(self, **sections: Mapping[str, Any]) -> "Scene":
        """A new scene with some keys of some sections changed."""
        data = self.to_dict()
        for name, values in sections.items():
            if name not in SECTIONS:
                _fail("scene", name, f"unknown section; allowed: {', '.join(SECTIONS)}")
            data[name].update(values)
            if name == "tube" and "length_m" in values and "phi" not in values:
                data[name]["phi"] = None
            if name == "tube" and "phi" in values and "length_m" not in values:
                data[name]["length_m"] = None
            if name == "drive" and "amplitude_m" in values and "Gamma" not in values:
                data[name]["Gamma"] = None
            if name == "drive" and "Gamma" in values and "amplitude_m" not in values:
                data[name]["amplitude_m"] = None
        return Scene.from_dict(data)
