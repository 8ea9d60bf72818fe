"""A run's final state in its file, and what a run continued from it may change.

Every run file holds the kernel's state where the run ended (all of
:class:`granpipe.kernels.layout.KernelState`) as the ``final_*`` variables of
:data:`granpipe.variables.RUN_STATE_VARIABLES`, and the period it ended at as
``final_period``. ``granpipe.simulate.simulate(scene, continue_from=ds)``
starts from it: 600 periods continued for 400 are, bit for bit, the run of
1000 (tests/test_continue.py). A continued run stores where it began as the
``start_*`` variables, the parent's final state as it was stored, so that
``state_digest(run, "start")`` is the parent's :func:`final_state_digest`.

What a continued scene may change (:func:`check_continuable`; anything else
is refused by name, before any work):

=========================  ===================================================
drive.Gamma, .amplitude_m  the walls are at their rest position at a period
                           boundary (sin 2 pi f P0 T = 0 up to rounding), so
                           their position stays continuous; their velocity
                           jumps with the amplitude
contact.eta_sep            within (0, 1): the contacts' phases (compression,
                           separation, the ramp's band) are decided by overlap
                           rates against thresholds that do not depend on it
integration.periods,       how long the run is and what it records;
.transient_periods,        transient periods and trajectory windows count from
.duration_s, observables   the continued run's own start
integration.contact_steps, how the event integrator steps: no closed-form pair
.closed_form_pairs,        is open at a period boundary, and its other work
.max_overlap_fraction,     arrays are recomputed at every call
.min_steps_per_contact
integration.dt_s           for the event integrator only, which has no step
initial                    ignored: the start is the parent's final state
=========================  ===================================================

Refused: grains.* (the state's positions, masses and stored energies),
tube.* (the positions lie in that tube), drive.frequency_Hz (the boundary
is a zero of the walls' phase only for the same drive), contact.switch,
.switch_width_m_s, .reload_speed_m_s and effects.* (the contacts' phases
were decided under that switch rule and those effects; without dissipation
they are not kept), integration.integrator (each keeps its own clock) and
dt_s for Verlet (its time is its step count times dt).

Where the drive or eta_sep changes, the event integrator recomputes its
forces from the state at the start, as every call does; the reference
integrator carries its last step's forces (in ``a``) and trapezoid values, so
:func:`reevaluate_verlet_boundary` evaluates them again under the new drive
and law.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from granpipe.kernels import contact as law
from granpipe.kernels import layout as L
from granpipe.kernels.chain import Flags, read_chain
from granpipe.scene import Scene, SceneError
from granpipe.stored_state import PERIOD, STATE_PARTS
from granpipe.variables import Contents


class ContinuationError(SceneError):
    """A run cannot be continued from this dataset with this scene."""


def _dtype(field: str | None) -> type:
    return np.int64 if field in ("counters", None) else np.float64


def state_variables(state: L.KernelState, period: int, prefix: str) -> dict[str, np.ndarray]:
    """The state at the start of ``period`` as registered variables ``<prefix>_*``."""
    out = {}
    for name, field, column in STATE_PARTS:
        array = getattr(state, field)
        out[f"{prefix}_{name}"] = np.array(array if column is None else array[..., column], dtype=_dtype(field))
    out[f"{prefix}_{PERIOD}"] = np.array(period, dtype=np.int64)
    return out


def _names(prefix: str) -> list[str]:
    return [f"{prefix}_{name}" for name, _, _ in STATE_PARTS] + [f"{prefix}_{PERIOD}"]


def _stored(ds: xr.Dataset, prefix: str) -> dict[str, np.ndarray]:
    missing = [name for name in _names(prefix) if name not in ds.variables]
    if missing:
        raise ContinuationError(
            f"the dataset has no {prefix} state ({', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''} "
            f"missing): not a run file of granpipe simulate, or one written before runs stored their final state")
    parts = {name: np.asarray(ds[name].values) for name in _names(prefix)}
    n = parts[f"{prefix}_x"].shape
    for name, field, _ in STATE_PARTS:
        want = {"x": n, "v": n, "a": n, "contacts": (n[0] + 1,), "detectors": (2,)}.get(field, ())
        if len(n) != 1 or parts[f"{prefix}_{name}"].shape != want:
            raise ContinuationError(f"{prefix}_{name} has shape {parts[f'{prefix}_{name}'].shape}, "
                                    f"not {want}: the stored state is damaged")
    return parts


def read_state(ds: xr.Dataset, prefix: str = "final") -> tuple[L.KernelState, int]:
    """The KernelState stored as ``<prefix>_*`` and its period; columns the layout
    leaves unnamed are zero, as the kernels leave them."""
    parts = _stored(ds, prefix)
    n = parts[f"{prefix}_x"].shape[0]
    state = L.KernelState(x=np.zeros(n), v=np.zeros(n), a=np.zeros(n), contacts=np.zeros((n + 1, L.NCS)),
                          detectors=np.zeros((2, L.NPS)), scalars=np.zeros(L.NKS),
                          counters=np.zeros(L.NSC, dtype=np.int64))
    for name, field, column in STATE_PARTS:
        target = getattr(state, field)
        if column is None:
            target[:] = parts[f"{prefix}_{name}"]
        else:
            target[..., column] = parts[f"{prefix}_{name}"]
    return state, int(parts[f"{prefix}_{PERIOD}"])


def state_digest(ds: xr.Dataset, prefix: str = "final") -> str:
    """SHA-256 (hex) of the ``<prefix>_*`` state variables: each name (without the
    prefix, so that a start state has the digest of the final state it is) and its
    values' bytes (little-endian float64, or int64 for counters and the
    period), in the order of :data:`STATE_PARTS`, the period last."""
    parts = _stored(ds, prefix)
    digest = hashlib.sha256()
    for (name, field, _), stored in zip(STATE_PARTS + ((PERIOD, None, None),), _names(prefix)):
        digest.update(name.encode() + b"\0")
        digest.update(np.ascontiguousarray(parts[stored], dtype=np.dtype(_dtype(field)).newbyteorder("<")).tobytes())
    return digest.hexdigest()


def final_state_digest(ds: xr.Dataset) -> str:
    """SHA-256 (hex) of a run's final state (:func:`state_digest`): what a run
    continued from it starts from, bit for bit."""
    return state_digest(ds, "final")


def parent_scene(ds: xr.Dataset) -> Scene:
    """The scene a run was made with, from its ``scene`` attribute."""
    text = ds.attrs.get("scene") if isinstance(ds, (xr.Dataset, Contents)) else None
    if not isinstance(text, str):
        raise ContinuationError("continue_from must be a run Dataset of granpipe simulate (or one read back "
                                "with granpipe.datasets.open_dataset), with its scene in the attributes")
    try:
        return Scene.from_dict(json.loads(text))
    except (ValueError, SceneError) as err:
        raise ContinuationError(f"the run's scene attribute is not a valid scene ({err})") from None


_ANY = None
MAY_CHANGE = {
    "drive": ("Gamma", "amplitude_m"),
    "contact": ("eta_sep",),
    "integration": ("periods", "transient_periods", "duration_s", "contact_steps", "closed_form_pairs",
                    "max_overlap_fraction", "min_steps_per_contact"),
    "observables": _ANY,
    "initial": _ANY,
}
"""What a continued scene may set differently from the run it continues (module table)."""

WHY_KEPT = {
    "grains": "the state's positions, masses and stored energies are those grains'",
    "tube": "the state's positions lie in that tube",
    "drive": "a period boundary is a rest position of the walls only for the same drive frequency",
    "contact": "the contacts' phases were decided under that switch rule",
    "effects": "the state was made with those effects (without dissipation the contacts' phases are not kept)",
    "integration": "each integrator keeps its own clock (Verlet's time is its step count times dt)",
}


def check_continuable(parent: Scene, scene: Scene) -> None:
    """Refuse (ContinuationError, by parameter) a scene that a run of ``parent``
    cannot be continued with (module table)."""
    before, after = parent.to_dict(), scene.to_dict()
    for section, keys in after.items():
        allowed = MAY_CHANGE.get(section, ())
        for key, value in keys.items():
            if value == before[section][key] or allowed is _ANY or key in allowed:
                continue
            if section == "integration" and key == "dt_s" and scene.integration.integrator == "event":
                continue
            raise ContinuationError(f"{section}.{key} = {value!r}: a continued run keeps the value of the run "
                                    f"it continues ({before[section][key]!r}): {WHY_KEPT[section]}")
    dissipative = [s.effects.dissipation and s.contact.eta_sep < 1.0 for s in (parent, scene)]
    if dissipative[0] != dissipative[1]:
        raise ContinuationError(
            f"contact.eta_sep = {scene.contact.eta_sep!r}: a continued run may change it only within (0, 1) "
            f"({parent.contact.eta_sep!r} before): {WHY_KEPT['effects']}")
    integ = parent.integration
    if integ.duration_s is not None and integ.duration_s < integ.periods / parent.drive.frequency_Hz * (1 - 1e-12):
        raise ContinuationError(
            f"the run continued from ended inside a period (integration.duration_s = {integ.duration_s!r}); "
            f"a run continues from a period boundary only")


@dataclass(frozen=True)
class Origin:
    """Where a continued run starts: the parent's scene, and its final state
    (as stored), period and digest."""

    scene: Scene
    state: L.KernelState
    period: int
    digest: str


def origin(continue_from: xr.Dataset, scene: Scene) -> Origin:
    """The start of ``scene`` continued from the run ``continue_from``, checked."""
    parent = parent_scene(continue_from)
    check_continuable(parent, scene)
    state, period = read_state(continue_from, "final")
    if state.x.shape[0] != parent.grains.N:
        raise ContinuationError(f"final_x holds {state.x.shape[0]} grains, the run's scene {parent.grains.N}: "
                                f"the stored state is damaged")
    return Origin(scene=parent, state=state, period=period, digest=final_state_digest(continue_from))


def _verlet_eta(k, dissipation: bool, phase: float, rate: float) -> float:
    """eta of Verlet's contact law (kernels/verlet.py: _contact_forces) at a half-step rate."""
    if not dissipation:
        return 1.0
    if k.ramp:
        return law.ramp_eta(rate, k.eta_sep, k.half_width)
    return k.eta_sep if phase == L.PHASE_SEPARATION else 1.0


def reevaluate_verlet_boundary(state: L.KernelState, params_before: np.ndarray, flags_before: Flags,
                               params: np.ndarray, flags: Flags) -> None:
    """Evaluate the forces of Verlet's last step again under a new drive or
    eta_sep, in place: the accelerations, the walls' power and the dissipation
    rate that start the next step and its trapezoids. The positions, the
    half-step rates (v - a dt / 2) and the walls' position are those the step
    saw, up to rounding; the kinetic and elastic energies do not change."""
    before, after = read_chain(params_before, flags_before), read_chain(params, flags)
    x, v, a, cs = state.x, state.v, state.a, state.contacts
    n = x.shape[0]
    t = state.counters[L.SC_STEP] * after.dt
    om = after.omega
    v_half = v - 0.5 * after.dt * a
    x_wall = before.amplitude * math.sin(om * t)
    v_wall_half = before.amplitude * om * math.cos(om * (t - 0.5 * after.dt))
    v_wall = after.amplitude * om * math.cos(om * t)
    force, elastic = np.zeros(n + 1), np.zeros(n + 1)
    for c in range(n + 1):
        delta, rate = law.overlap(c, n, x, v_half, after.radius, after.diameter, after.x_left0 + x_wall,
                                  after.x_right0 + x_wall, v_wall_half)
        if delta > 0.0:
            elastic[c] = law.elastic_force(law.stiffness_of(c, n, after.k_grain, after.k_wall), delta)
            force[c] = _verlet_eta(after, flags.dissipation, cs[c, L.CS_PHASE], rate) * elastic[c]
    a[:] = (force[:-1] - force[1:]) / after.mass + after.gravity
    dissipation = 0.0
    if flags.dissipation:
        for c in range(n + 1):
            if force[c] < elastic[c]:
                dissipation -= (elastic[c] - force[c]) * law.closing_rate(c, n, v, v_wall)
    state.scalars[L.KS_POWER_LEFT] = force[0] * v_wall
    state.scalars[L.KS_POWER_RIGHT] = -force[n] * v_wall
    state.scalars[L.KS_DISSIPATION] = dissipation
