"""A run's states for people: the state table of
:func:`granpipe.analysis.summarize_run` as rows, as text and as JSON.

``granpipe summarize`` prints it, and the animation's title reads the state of
each frame from the same rows. Nothing here analyses: every number is a
variable of the summary, or a ratio of two (E_t / E_1 is ``state_E_t`` over
``master_energy_n1``, the master-equation energy of one resonant grain).

Windows left out are :func:`granpipe.analysis.summary.default_windows`, the
run's second half and last tenth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import xarray as xr

from granpipe.analysis import steady, summarize_run
from granpipe.analysis.phase import WALLS
from granpipe.analysis.summary import WindowError

NEEDED = {"impact_count": "impacts", "kinetic_energy": "energy"}
"""Run variables the summary reads, and the scene's observables flag that records each."""


class RunStatesError(ValueError):
    """A run cannot be summarised as asked; the message names the option or
    the missing recording."""


def _first_recorded_period(ds: xr.Dataset) -> int:
    try:
        return steady.first_recorded_period(ds)
    except ValueError as err:
        raise RunStatesError(f"{err}: integration.transient_periods covers the whole run") from None


def check_recorded(ds: xr.Dataset) -> None:
    """Refuse a run that lacks a recording the summary needs."""
    for name, flag in NEEDED.items():
        if name not in ds:
            raise RunStatesError(
                f"the run has no {name!r}: it was simulated with observables.{flag} off; the states "
                f"need it, so simulate again with observables.{flag}: true (the default)")


def summarize(ds: xr.Dataset, window=None, energy_window=None,
              names: tuple[str, str] = ("window", "energy_window")) -> xr.Dataset:
    """:func:`granpipe.analysis.summarize_run` over the given windows ([start,
    end) periods, the run's defaults where None), after refusing a run
    without impacts or energies; each error names the option as ``names``
    spell it (the CLI passes its flags)."""
    check_recorded(ds)
    _first_recorded_period(ds)
    option = dict(zip(("window", "energy_window"), names))
    if window is not None:
        window = _whole_periods(window, option["window"])
    if energy_window is not None:
        energy_window = _whole_periods(energy_window, option["energy_window"])
    try:
        return summarize_run(ds, window=window, energy_window=energy_window)
    except WindowError as err:
        raise RunStatesError(f"{option[err.name]} = {err.window!r}: {err.reason}") from None


def _whole_periods(window, name: str) -> tuple[int, int]:
    try:
        start, end = (float(w) for w in window)
        ok = start.is_integer() and end.is_integer() and not isinstance(window, str)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise RunStatesError(f"{name} = {window!r}: must be START:END, two whole periods, e.g. 500:1000")
    return int(start), int(end)


@dataclass(frozen=True)
class StateRow:
    """One state of the summary's table (periods [start, end))."""

    index: int
    start: int
    end: int
    transient: bool
    n_resonant: int            # -1 for the transient
    mode: str                  # NRM / PRM / CRM, or 'transient'
    E_t_J: float
    E_t_over_E1: float
    mean_impact_phase: tuple[float, float]        # left, right wall [periods]
    impact_phase_resultant: tuple[float, float]   # left, right wall

    def label(self) -> str:
        return "transient" if self.transient else f"n = {self.n_resonant} ({self.mode})"


def state_rows(summary: xr.Dataset) -> list[StateRow]:
    """The summary's states, in time order."""
    e_1 = float(summary["master_energy_n1"])
    return [
        StateRow(
            index=int(s), start=int(summary["state_start"][s]), end=int(summary["state_end"][s]),
            transient=bool(summary["state_is_transient"][s]),
            n_resonant=int(summary["state_n_resonant"][s]), mode=str(summary["state_mode"][s].values),
            E_t_J=float(summary["state_E_t"][s]), E_t_over_E1=float(summary["state_E_t"][s]) / e_1,
            mean_impact_phase=tuple(float(p) for p in summary["state_mean_impact_phase"][s].values),
            impact_phase_resultant=tuple(float(r) for r in summary["state_impact_phase_resultant"][s].values),
        )
        for s in range(summary.sizes["state"])
    ]


def state_at(rows: list[StateRow], period: int) -> StateRow:
    """The state holding a period (the last one for a period past the run)."""
    for row in rows:
        if row.start <= period < row.end:
            return row
    return rows[-1] if period >= rows[-1].end else rows[0]


def switches(rows: list[StateRow]) -> list[tuple[StateRow, StateRow]]:
    """Consecutive pairs of steady states: the summary's switches (its
    ``n_switches`` counts them; the end of the transient is not one)."""
    return [(a, b) for a, b in zip(rows, rows[1:]) if not a.transient]


def _finite(value: float) -> float | None:
    return None if math.isnan(value) else value


def _walls(values: tuple[float, float]) -> dict[str, float | None]:
    return {wall: _finite(v) for wall, v in zip(WALLS, values)}


def to_dict(summary: xr.Dataset) -> dict:
    """The state table and the window results, JSON-ready (NaN as None)."""
    rows = state_rows(summary)
    e_1 = float(summary["master_energy_n1"])
    return {
        "run": {"N": int(summary.attrs["N"]), "phi": float(summary.attrs["phi"]),
                "Gamma": float(summary.attrs["Gamma"]), "f_Hz": float(summary.attrs["f"])},
        "window": [int(p) for p in summary.attrs["analysis_window"]],
        "energy_window": [int(p) for p in summary.attrs["energy_window"]],
        "E_1_J": e_1,
        "window_result": {
            "n_resonant": int(summary["n_resonant"]), "mode": str(summary["mode"].values),
            "E_t_J": float(summary["E_t"]), "E_t_over_E1": float(summary["E_t"]) / e_1,
            "spans_switch": bool(summary["window_spans_switch"]),
            "final_state": int(summary["window_final_state"]),
        },
        "transient_end_period": int(summary["transient_end_period"]),
        "states": [
            {"index": r.index, "start_period": r.start, "end_period": r.end, "transient": r.transient,
             "n_resonant": r.n_resonant, "mode": r.mode, "E_t_J": _finite(r.E_t_J),
             "E_t_over_E1": _finite(r.E_t_over_E1), "mean_impact_phase": _walls(r.mean_impact_phase),
             "impact_phase_resultant": _walls(r.impact_phase_resultant)}
            for r in rows
        ],
        "switches": [
            {"period": b.start, "from_state": a.index, "to_state": b.index,
             "from_n_resonant": a.n_resonant, "to_n_resonant": b.n_resonant,
             "from_mode": a.mode, "to_mode": b.mode}
            for a, b in switches(rows)
        ],
    }


def _number(value: float, digits: int) -> str:
    return "-" if math.isnan(value) else f"{value:.{digits}f}"


def format_table(summary: xr.Dataset) -> str:
    """The states as a text table, the switches and the window results."""
    rows = state_rows(summary)
    out = ["states (granpipe.analysis.summarize_run); phase: circular mean phase of each period's "
           "largest impact at the left (L) and right (R) wall; res: its resultant length (1: locked)",
           f"{'periods':>13}  {'n':>2}  {'mode':<9}  {'E_t/E_1':>7}  {'phase L':>7}  {'res L':>5}  "
           f"{'phase R':>7}  {'res R':>5}"]
    for r in rows:
        n = "-" if r.transient else str(r.n_resonant)
        out.append(f"{f'[{r.start}, {r.end})':>13}  {n:>2}  {r.mode:<9}  {_number(r.E_t_over_E1, 2):>7}  "
                   f"{_number(r.mean_impact_phase[0], 3):>7}  {_number(r.impact_phase_resultant[0], 2):>5}  "
                   f"{_number(r.mean_impact_phase[1], 3):>7}  {_number(r.impact_phase_resultant[1], 2):>5}")
    pairs = switches(rows)
    out.append("switches: none" if not pairs else "switches:")
    out.extend(f"  period {b.start}: {a.label()} -> {b.label()}" for a, b in pairs)
    w0, w1 = summary.attrs["analysis_window"]
    e0, e1 = summary.attrs["energy_window"]
    final = rows[int(summary["window_final_state"])]
    e_t_over_e1 = float(summary["E_t"]) / float(summary["master_energy_n1"])
    out.append(f"window [{w0}, {w1}): n = {int(summary['n_resonant'])} ({summary['mode'].values})"
               f"{', spans a switch' if bool(summary['window_spans_switch']) else ''}; "
               f"ends in state {final.index}, {final.label()}")
    out.append(f"energy window [{e0}, {e1}): E_t / E_1 = {e_t_over_e1:.3f} "
               f"(E_1 = {float(summary['master_energy_n1']):.4g} J, master equation at n = 1)")
    return "\n".join(out)
