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

Allowed values: every key declares its own (:class:`Allowed`, in the field's
metadata); ``granpipe parameters`` prints them all with their defaults
(:func:`parameter_table`). The ranges are generous physical bounds (grains of
a nanometre to 10 m, soft gels to diamond, drives of 1 mHz to 1 MHz) chosen
so that no derived quantity (:func:`granpipe.physics.derive`) can overflow;
the scene checks that every derived quantity is finite all the same, in one
place (:meth:`Scene.__post_init__`). An integral parameter takes an integer
or a float of integral value (5.0 is 5); 5.5, "5" and true are refused. A
scene that would not fit in memory is refused by :mod:`granpipe.resources`:
that limit is the machine's, not the scene's.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import numbers
import reprlib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, ClassVar, Mapping

import yaml

INTEGRATORS = ("verlet", "event")
SWITCH_RULES = ("ramp", "hysteresis")

N_MAX = 100_000
"""Most grains in a chain (the study's chains have 1 to 50)."""
PERIODS_MAX = 10_000_000
"""Most drive periods in a run (the paper runs 1000; 1e7 periods of the event
integrator take about half an hour at N = 5)."""
SPEED_MAX_M_S = 1.0e3
"""Largest initial grain speed, and approach speed of a calibration collision
(:mod:`granpipe.collide`) [m/s]: beyond it Hertz contact means nothing."""


class SceneError(ValueError):
    """A scene parameter is missing, malformed or out of its allowed range."""


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlong = 40


def _fail(path: str, value: Any, allowed: str) -> None:
    # reprlib: a fuzzed value (a megabyte string, a deeply nested list) gives a short message
    raise SceneError(f"{path} = {_REPR.repr(value)}: {allowed}")


def _text_hint(value: Any) -> str:
    """Why a number written as text was refused (YAML 1.1 reads 1e-8 as text)."""
    if not isinstance(value, str) or not value.isascii():
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    hint = "; a quoted number is text"
    if "e" in value.lower():
        hint += (" (YAML reads an exponent as a number only with a decimal point and a "
                 "signed exponent: write 1.0e-8 or 1.0e+10)")
    return hint


@dataclass(frozen=True)
class Allowed:
    """The values one parameter takes. :meth:`check` returns the value in its
    canonical form (an int for an integral float, 0.0 for -0.0, a float for a
    numpy scalar) or raises :class:`SceneError` with :meth:`describe` in it."""

    kind: str                       # "integer", "number", "flag" or "choice"
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False          # None allowed: half of an either/or pair, or "not set"

    def describe(self) -> str:
        if self.kind == "flag":
            return "must be true or false"
        if self.kind == "choice":
            return f"must be one of {', '.join(self.choices)}"
        if self.kind == "integer":
            what, bound = "an integer", lambda x: f"{int(x)}"
        else:
            what, bound = "a number", lambda x: f"{x:g}"
        if math.isinf(self.low) and math.isinf(self.high):
            return "must be a finite number"
        left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
        return f"must be {what} in {left}{bound(self.low)}, {bound(self.high)}{right}"

    def contains(self, x: float) -> bool:
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def check(self, path: str, value: Any) -> Any:
        if value is None and self.optional:
            return None
        if self.kind == "flag":
            if not isinstance(value, bool):
                _fail(path, value, self.describe())
            return value
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                _fail(path, value, self.describe())
            return value
        x = self._real(path, value)
        if not self.contains(x):
            _fail(path, value, self.describe())
        return x

    def _real(self, path: str, value: Any) -> int | float:
        """value as an int (integer kind) or a finite float, else a SceneError."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            _fail(path, value, self.describe() + _text_hint(value))
        if self.kind == "integer" and isinstance(value, numbers.Integral):
            return int(value)
        try:
            x = float(value)
        except OverflowError:   # an int of 400 digits
            _fail(path, value, self.describe())
        if not math.isfinite(x) or (self.kind == "integer" and not x.is_integer()):
            _fail(path, value, self.describe())
        return int(x) if self.kind == "integer" else x + 0.0  # + 0.0: -0.0 is 0.0


def integer(low: int, high: int) -> Allowed:
    return Allowed("integer", low, high)


def number(low: float = -math.inf, high: float = math.inf, *, low_open: bool = False,
           high_open: bool = False, optional: bool = False) -> Allowed:
    return Allowed("number", low, high, low_open, high_open, optional=optional)


FLAG = Allowed("flag")


def one_of(*choices: str) -> Allowed:
    return Allowed("choice", choices=choices)


def param(default: Any, allowed: Allowed) -> Any:
    """A section field with its default and its allowed values."""
    return field(default=default, metadata={"allowed": allowed})


@dataclass(frozen=True)
class EitherOr:
    """Two keys of a section that say one thing two ways: exactly one is
    given, and giving one (in a mapping, or to :meth:`Scene.replace`) clears
    the other's default. ``other`` turns the given key's value into the
    other key's, so that the other key's range holds too."""

    keys: tuple[str, str]
    relation: str
    other: Callable[["Scene", str, float], float]


def _tube_other(scene: "Scene", key: str, value: float) -> float:
    return scene.grains.N * scene.grains.diameter_m / value   # L = N d / phi, phi = N d / L


def _drive_other(scene: "Scene", key: str, value: float) -> float:
    from granpipe import physics

    f = scene.drive.frequency_Hz
    if key == "Gamma":
        return physics.amplitude_from_gamma_m(value, f)
    return physics.gamma_from_amplitude(value, f)


EITHER_OR: dict[str, EitherOr] = {
    "tube": EitherOr(("phi", "length_m"), "phi = N d / L", _tube_other),
    "drive": EitherOr(("Gamma", "amplitude_m"), "Gamma = A (2 pi f)^2 / g", _drive_other),
}


def allowed(path: str) -> Allowed:
    """The allowed values of a parameter, e.g. ``allowed("drive.amplitude_m")``."""
    section, key = path.split(".")
    return next(f.metadata["allowed"] for f in fields(SECTIONS[section]) if f.name == key)


def _clear_partner(section: str, values: dict, given: Mapping) -> None:
    """Giving one key of an either/or pair clears the other (it is then derived)."""
    pair = EITHER_OR.get(section)
    if pair is None:
        return
    a, b = pair.keys
    if a in given and b not in given:
        values[b] = None
    elif b in given and a not in given:
        values[a] = None


class _Section:
    """Checks every field against its :class:`Allowed` (storing the canonical
    value), then the either/or pair, then the section's own rules."""

    section: ClassVar[str]

    def __post_init__(self) -> None:
        for f in fields(self):
            rule = f.metadata.get("allowed")
            if rule is not None:
                value = rule.check(f"{self.section}.{f.name}", getattr(self, f.name))
                object.__setattr__(self, f.name, value)
        pair = EITHER_OR.get(self.section)
        if pair is not None:
            given = {k: getattr(self, k) for k in pair.keys}
            if sum(v is not None for v in given.values()) != 1:
                _fail(self.section, given, f"give exactly one of {' and '.join(pair.keys)}")
        self._check()

    def _check(self) -> None:
        """Rules that tie several keys of the section together."""


@dataclass(frozen=True)
class Grains(_Section):
    """Identical spheres [SI units]. Per-grain values can replace scalars later."""

    section: ClassVar[str] = "grains"
    N: int = param(5, integer(1, N_MAX))
    diameter_m: float = param(5.0e-3, number(1.0e-9, 10.0))
    density_kg_m3: float = param(7800.0, number(1.0, 1.0e5))
    youngs_modulus_Pa: float = param(1.0e10, number(1.0e3, 1.0e13))
    poisson_ratio: float = param(0.3, number(-1.0, 0.5, low_open=True, high_open=True))


@dataclass(frozen=True)
class Tube(_Section):
    """The tube, by filling fraction phi = N d / L or by its length L [m].

    phi at most 0.999 keeps a clearance L - N d that the floats resolve (at
    phi -> 1 it rounds to 0 and the fastest-impact estimate divides by 0)."""

    section: ClassVar[str] = "tube"
    phi: float | None = param(0.5, number(1.0e-6, 0.999, optional=True))
    length_m: float | None = param(None, number(0.0, 1.0e4, low_open=True, optional=True))


@dataclass(frozen=True)
class Drive(_Section):
    """Both walls vibrate in phase: x_wall(t) = x_wall(0) + A sin(2 pi f t)."""

    section: ClassVar[str] = "drive"
    Gamma: float | None = param(20.0, number(0.0, 1.0e6, optional=True))
    amplitude_m: float | None = param(None, number(0.0, 100.0, optional=True))
    frequency_Hz: float = param(50.0, number(1.0e-3, 1.0e6))


@dataclass(frozen=True)
class Contact(_Section):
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
    ``reload_speed_m_s``. Its decisions depend on the step: the touching start
    does not converge as dt shrinks. And where the neighbours press a contact
    so that its rate stays near zero, it chatters between the two phases at
    every crossing of 0 and ``reload_speed_m_s``, which the event integrator
    locates one by one: N = 20, phi 0.7, Gamma 39.6, 10 Hz, eta_sep 0.5 under
    gravity (benchmarks/scan_scenes.py's scene 252) makes 37 million events in
    5 periods, grain 0 switching every 2e-9 s for a while, and takes 223 s;
    with the ramp 20,507 events and 7 s.
    """

    section: ClassVar[str] = "contact"
    eta_sep: float = param(0.9, number(1.0e-3, 1.0))
    switch: str = param("ramp", one_of(*SWITCH_RULES))
    switch_width_m_s: float = param(1.0e-3, number(0.0, SPEED_MAX_M_S))
    reload_speed_m_s: float = param(1.0e-4, number(0.0, SPEED_MAX_M_S))


@dataclass(frozen=True)
class Effects(_Section):
    """Which physics is on; a disabled effect is compiled out of the kernel."""

    section: ClassVar[str] = "effects"
    dissipation: bool = param(True, FLAG)
    wall_motion: bool = param(True, FLAG)
    gravity: bool = param(False, FLAG)
    gravity_m_s2: float = param(-9.81, number(-1.0e4, 1.0e4))


@dataclass(frozen=True)
class Integration(_Section):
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

    section: ClassVar[str] = "integration"
    integrator: str = param("event", one_of(*INTEGRATORS))
    dt_s: float = param(1.0e-8, number(1.0e-15, 1.0))
    contact_steps: int = param(32, integer(8, 1_000_000))
    closed_form_pairs: bool = param(True, FLAG)
    periods: int = param(1000, integer(1, PERIODS_MAX))
    duration_s: float | None = param(None, number(0.0, 1.0e10, low_open=True, optional=True))
    transient_periods: int = param(0, integer(0, PERIODS_MAX - 1))
    max_overlap_fraction: float = param(0.05, number(0.0, 0.5, low_open=True, high_open=True))
    min_steps_per_contact: int = param(50, integer(1, 1_000_000))

    def _check(self) -> None:
        if self.transient_periods >= self.periods:
            _fail("integration.transient_periods", self.transient_periods,
                  f"must be < integration.periods = {self.periods}")


WINDOW_BOUND = number(0.0, PERIODS_MAX)
"""Where a trajectory window's ends may lie [periods] (and within the run)."""


@dataclass(frozen=True)
class Observables(_Section):
    """Which recordings the kernel makes; an unrequested one costs nothing.

    ``trajectory_windows`` are [first, last) period pairs; samples are taken
    every ``trajectory_interval_s`` inside them. An impact is a wall-force
    peak that the force falls below ``peak_drop_ratio`` times on both sides
    (see :mod:`granpipe.kernels.recorders`). Capacities bound the buffers;
    a full buffer stops the run with an error, never drops data.
    """

    section: ClassVar[str] = "observables"
    energy: bool = param(True, FLAG)
    impacts: bool = param(True, FLAG)
    episodes: bool = param(True, FLAG)
    trajectory_windows: tuple[tuple[float, float], ...] = ()
    trajectory_interval_s: float = param(1.0e-4, number(1.0e-12, 1.0e6))
    peak_drop_ratio: float = param(0.5, number(0.0, 1.0, low_open=True, high_open=True))
    episodes_per_period: int = param(400, integer(1, 1_000_000))
    impacts_per_period: int = param(100, integer(1, 1_000_000))
    trajectory_capacity: int = param(2_000_000, integer(1, 10_000_000_000))

    def _check(self) -> None:
        windows = self.trajectory_windows
        if not isinstance(windows, (list, tuple)):
            _fail("observables.trajectory_windows", windows,
                  "must be a list of [first, last) period pairs")
        clean = []
        for i, w in enumerate(windows):
            path = f"observables.trajectory_windows[{i}]"
            if not isinstance(w, (list, tuple)) or len(w) != 2:
                _fail(path, w, "must be a pair [first, last) of periods")
            a, b = (WINDOW_BOUND.check(path, x) for x in w)
            if b <= a:
                _fail(path, w, "needs first < last")
            clean.append((a, b))
        object.__setattr__(self, "trajectory_windows", tuple(clean))

    @property
    def trajectory(self) -> bool:
        return bool(self.trajectory_windows)


INITIAL_VALUES = {"positions_m": number(), "velocities_m_s": number(-SPEED_MAX_M_S, SPEED_MAX_M_S)}
"""What each grain's initial value may be (positions must also lie in the tube)."""


@dataclass(frozen=True)
class Initial(_Section):
    """Initial state; None means the paper's: at rest, each grain barely
    touching the next, the leftmost barely touching the left wall."""

    section: ClassVar[str] = "initial"
    positions_m: tuple[float, ...] | None = None
    velocities_m_s: tuple[float, ...] | None = None

    def _check(self) -> None:
        for name, allowed in INITIAL_VALUES.items():
            value = getattr(self, name)
            if value is None:
                continue
            if not isinstance(value, (list, tuple)):
                _fail(f"initial.{name}", value, "must be a list of numbers, one per grain")
            clean = tuple(allowed.check(f"initial.{name}[{i}]", x) for i, x in enumerate(value))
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
        for name, section in SECTIONS.items():
            if not isinstance(getattr(self, name), section):
                _fail(name, getattr(self, name),
                      f"must be a granpipe.scene.{section.__name__} (Scene.from_dict takes mappings)")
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
        self._check_either_or_partners()
        from granpipe import physics

        _check_derived(self)
        if self.initial.positions_m is not None:
            physics.check_initial_positions(self)
        # The step guard belongs to validation, so that a scene that cannot run
        # fails where it is made (a Snakemake config at parse time), not in a job.
        physics.check_resolvable(self)

    def _check_either_or_partners(self) -> None:
        """The key of a pair that was not given, derived from the one that was,
        must lie in its own range: phi = 0.5 of 1e5 grains of 10 m is a tube
        longer than any allowed, and a length at or below N d a phi >= 1."""
        for name, pair in EITHER_OR.items():
            section = getattr(self, name)
            given, other = pair.keys if getattr(section, pair.keys[0]) is not None else pair.keys[::-1]
            value = getattr(section, given)
            derived = pair.other(self, given, value)
            other_allowed = allowed(f"{name}.{other}")
            if not (math.isfinite(derived) and other_allowed.contains(derived)):
                _fail(f"{name}.{given}", value,
                      f"gives {other} = {derived:.6g} ({pair.relation}), which {other_allowed.describe()}")

    # -- construction -------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> "Scene":
        data = {} if data is None else data
        if not isinstance(data, Mapping):
            _fail("scene", data, "must be a mapping of sections")
        unknown = set(data) - set(SECTIONS)
        if unknown:
            _fail("scene", sorted(unknown, key=str), f"unknown section; allowed: {', '.join(SECTIONS)}")
        return cls(**{name: _section_from(name, data.get(name)) for name in SECTIONS})

    @classmethod
    def from_yaml(cls, path: str | Path) -> "Scene":
        """A scene from a YAML file; OSError (missing file, a folder) passes through."""
        try:
            text = Path(path).read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise SceneError(f"scene file {path}: not UTF-8 text") from None
        try:
            data = yaml.safe_load(text)
        except (yaml.YAMLError, RecursionError, ValueError) as err:
            # ValueError: an integer of more digits than Python converts (4300)
            raise SceneError(f"scene file {path}: not valid YAML ({_REPR.repr(str(err))})") from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        return json.loads(self._json_in_field_order)

    @functools.cached_property
    def _json_in_field_order(self) -> str:
        # made once: a scene is frozen, and a batch job asks each run's scene for
        # its dict or JSON three times (its key, its start, its attributes)
        return json.dumps(dataclasses.asdict(self))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    def replace(self, **sections: Mapping[str, Any]) -> "Scene":
        """A new scene with some keys of some sections changed."""
        data = self.to_dict()
        for name, values in sections.items():
            if name not in SECTIONS:
                _fail("scene", name, f"unknown section; allowed: {', '.join(SECTIONS)}")
            if not isinstance(values, Mapping):
                _fail(name, values, "must be a mapping")
            data[name].update(values)
            _clear_partner(name, data[name], given=values)
        return Scene.from_dict(data)


def _section_from(name: str, values: Any):
    """One section from its mapping (None or absent: all defaults)."""
    section = SECTIONS[name]
    values = {} if values is None else values
    if not isinstance(values, Mapping):
        _fail(name, values, "must be a mapping")
    allowed = [f.name for f in fields(section)]
    unknown = sorted((k for k in values if k not in allowed), key=str)
    if unknown:
        _fail(f"{name}.{unknown[0]}", values[unknown[0]], f"unknown key; allowed: {', '.join(sorted(allowed))}")
    values = dict(values)
    _clear_partner(name, values, given=values)
    return section(**values)


def _check_derived(scene: Scene) -> None:
    """Every derived quantity finite: the one place that makes sure the
    ranges above keep the physics in floating point."""
    from granpipe import physics

    try:
        derived = physics.derive(scene)
        bad = {k: v for k, v in derived.__dict__.items() if not math.isfinite(v)}
    except (ArithmeticError, ValueError) as err:
        bad = {"error": str(err)}
    if bad:
        raise SceneError(f"scene: derived quantities not finite ({_REPR.repr(bad)}); "
                         f"bring grains, tube and drive towards ordinary magnitudes")


def parameter_table() -> list[tuple[str, Any, str]]:
    """(parameter, default, allowed values) for every key of every section."""
    rows = []
    for name, section in SECTIONS.items():
        for f in fields(section):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            allowed = f.metadata.get("allowed")
            if allowed is not None:
                text = allowed.describe().removeprefix("must be ")
            elif name == "initial":
                text = (f"a list of N numbers, each {INITIAL_VALUES[f.name].describe().removeprefix('must be ')}"
                        + (", inside the tube" if f.name == "positions_m" else ""))
            else:
                text = f"a list of [first, last) pairs, each {WINDOW_BOUND.describe().removeprefix('must be ')}"
            rows.append((f"{name}.{f.name}", default, text + (" or null" if allowed and allowed.optional else "")))
    return rows
