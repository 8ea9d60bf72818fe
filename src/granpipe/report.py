"""The numbers of the Snakemake report's captions, from the results on disk.

Each figure's caption in the report (workflow/report/figure.rst, the one
caption of the one figure rule) includes the figure's static text,
workflow/report/<figure>.rst, and a fragment made by the ``caption`` rule,
results/captions/<figure>.rst, with docutils' ``include`` directive
(Snakemake renders a caption with Jinja2 and then as reStructuredText, from
the project folder). The fragment states the figure's numbers, computed here
from the datasets that granpipe.workflow.figures names for its caption, so
that a caption never quotes a number the results do not hold.

================  =====================================================  =========================
figure            numbers                                                read from
================  =====================================================  =========================
fig2_positions    each panel's state: n, mode, E_t / E_1, switches       the runs' summaries
fig3_phase        the linear fit per wall with standard errors           results/sweeps/fig3_phase_fit.nc
fig4_collisions   contact durations measured and in closed form          the run's summary
fig5_energy       the master equation's agreement, per point and state;  fig5 sweep, coexistence states,
                  the paper's n against the long runs' levels            results/sweeps/occupation.nc
fig6, fig7        points, modes found, coexistence, unresolved starts    the study's state table
fig7 (long runs)  per f: the most occupied level's share of the time,    results/sweeps/
                  where it holds under half, where its mode is not the   fig7_occupation.nc, where
                  replicas', switch rates, points without a switch       the config has the study
fig8_accuracy     each setting's errors and cost                         results/accuracy/...nc
fig9_hysteresis   the sweeps' modes in order, coexistence ranges,        coexistence states
                  mode I, where the paper's start is in a minority;      (granpipe.analysis.answer),
                  the step's dwell against the residence times           results/sweeps/occupation.nc
fig10_occupation  per N: the mean level and the most occupied level       results/sweeps/occupation.nc
                  per Gamma with intervals, onsets, the paper's start
                  against the occupation
fig11_residence   per N: attractors or metastable, residence range,       results/sweeps/occupation.nc
                  switch rate, where no run switched and the lifetime
                  bound there, switches expected in the paper's run
================  =====================================================  =========================

:func:`clip_page` writes the page that shows a clip (a GIF) in the report:
Snakemake's report shows PNG, SVG, JPEG, HTML and PDF results in place and
offers anything else as a download, so each clip is embedded in a small HTML
page of its own.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import xarray as xr

from granpipe import run_states
from granpipe.analysis import answer
from granpipe.analysis.modes import MODES, mode_name as mode_of
from granpipe.analysis.occupation import starts_against_occupation
from granpipe.analysis.phase import WALLS
from granpipe.analysis.states import mode_probabilities
from granpipe.analysis.sweep import final_state_view
from granpipe.tempfiles import atomic
from granpipe.wording import plural
from granpipe.workflow.figures import FIGURES

ROMAN = ("0", "I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X")


def number(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits; 'n/a' for NaN or None."""
    if value is None or not math.isfinite(float(value)):
        return "n/a"
    return f"{float(value):.{digits}g}"


def mode_name(n: int) -> str:
    return ROMAN[n] if 0 <= n < len(ROMAN) else str(n)


def bullets(lines: Sequence[str]) -> str:
    return "\n".join(f"- {line}" for line in lines) + "\n"


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (granpipe.tempfiles.atomic)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def state_line(summary: xr.Dataset) -> str:
    """A run's state at the end of its analysis window, as one caption phrase."""
    rows = run_states.state_rows(summary)
    final = rows[int(summary["window_final_state"])]
    w0, w1 = (int(p) for p in summary.attrs["analysis_window"])
    text = (f"Gamma = {float(summary.attrs['Gamma']):g}: {final.label()}, E_t / E_1 = "
            f"{number(final.E_t_over_E1)}, impact phase {number(final.mean_impact_phase[0])} (left) and "
            f"{number(final.mean_impact_phase[1])} (right)")
    pairs = run_states.switches(rows)
    if bool(summary["window_spans_switch"]):
        text += f"; the window [{w0}, {w1}) spans a switch, this state since period {final.start}"
    elif pairs:
        text += f"; {len(pairs)} switch(es) before the window"
    return text


def fig2_numbers(*summaries: xr.Dataset) -> str:
    return "Each panel's state (E_1: the master equation's energy of one resonant grain):\n\n" + bullets(
        [state_line(s) for s in sorted(summaries, key=lambda s: float(s.attrs["Gamma"]))])


def fig3_numbers(fit: xr.Dataset) -> str:
    lines = []
    for wall in WALLS:
        one = fit.sel(wall=wall).squeeze()
        lines.append(
            f"{wall} wall: theta_c = ({number(one['phase_fit_intercept'], 4)} +- "
            f"{number(one['phase_fit_intercept_stderr'], 2)}) + ({number(one['phase_fit_slope'], 4)} +- "
            f"{number(one['phase_fit_slope_stderr'], 2)}) Gamma, "
            f"from {plural(one['phase_fit_points'], 'locked point')} "
            f"with Gamma in [{number(one['phase_fit_Gamma_min'])}, {number(one['phase_fit_Gamma_max'])}]")
    return "The linear fits (periods; +-: one standard error):\n\n" + bullets(lines)


def fig4_numbers(summary: xr.Dataset) -> str:
    lines = []
    for kind in summary["contact_kind"].values:
        one = summary.sel(contact_kind=kind)
        lines.append(
            f"{str(kind).replace('_', '-')} contacts: median duration {number(one['contact_duration_T'], 4)} T "
            f"measured, {number(one['contact_duration_theory_T'], 4)} T in closed form (median ratio "
            f"{number(one['contact_duration_ratio'], 5)}), over {int(one['contact_episodes'])} contacts of the "
            f"analysis window at a median entry speed of {number(one['contact_entry_speed'])} m/s")
    return f"At Gamma = {float(summary.attrs['Gamma']):g}:\n\n" + bullets(lines)


def _ratio_stats(values: np.ndarray) -> str:
    values = values[np.isfinite(values)]
    if not values.size:
        return "no resonant points"
    within = np.mean(np.abs(values - 1.0) <= answer.MASTER_TOLERANCE)
    return (f"E_t / (n E_1) = {number(values.mean(), 4)} on average over {values.size}, from "
            f"{number(values.min(), 4)} to {number(values.max(), 4)}; {100 * within:.0f} % within "
            f"{100 * answer.MASTER_TOLERANCE:g} % of 1")


PAPER_RUN_PERIODS = 1000
"""The paper's protocol: one run of 1000 periods from its start, read at its end."""

ATTRACTOR_MAX_SWITCHES_PER_1000 = 0.2
"""At most this many switches per 1000 periods at every point of a chain (by the rate's 95 %
upper bound) makes its states effectively attractors on the paper's time scale: a 1000-period
run then switches with probability under 1 - exp(-0.2) = 18 %. The long runs of issue 22 put N = 3 at <= 0.07
and N = 4 at <= 0.17, and N = 5 at 0.5-1.05 over Gamma 17-23."""


def _most_occupied(p: xr.Dataset, n_grains: int) -> int:
    share = np.nan_to_num(p["occupation"].values[: n_grains + 1])
    return int(np.argmax(share)) if share.sum() > 0 else -1


def paper_against_occupation(pairs: Sequence[tuple[float, int, xr.Dataset]], n_grains: int) -> str:
    """The paper's n at each Gamma, ``pairs`` (Gamma, n, the occupation's point), against the
    long runs there: at how many Gammas it is the most occupied level, and where it is a level
    that holds under a quarter of the time."""
    pairs = [(g, n, p) for g, n, p in pairs if n >= 0]
    if not pairs:
        return "no Gamma to compare (no resolved level at period 1000 there)"
    same = sum(n == _most_occupied(p, n_grains) for _, n, p in pairs)
    rare = [f"{g:g} ({mode_name(n)}, {100 * float(np.nan_to_num(p['occupation'].values[n])):.0f} % of the time)"
            for g, n, p in pairs if float(np.nan_to_num(p["occupation"].values[n])) < 0.25]
    return (f"the paper's n is the long runs' most occupied level at {same} of {plural(len(pairs), 'Gamma')}"
            + (f"; a level holding under a quarter of their time at Gamma {', '.join(rare)}" if rare else ""))


def _occupation_at(occ: xr.Dataset, n_grains: int, gamma: float):
    """The occupation's point at (N, Gamma), or None where the long runs have no such point."""
    if n_grains not in occ["N"].values or gamma not in occ["Gamma"].values:
        return None
    p = occ.sel(N=n_grains, Gamma=gamma).isel(phi=0, f=0)
    return p if np.isfinite(float(p["runs"])) else None


def fig5_numbers(sweep: xr.Dataset, states: xr.Dataset, occ: xr.Dataset | None = None) -> str:
    lines = []
    ratio = final_state_view(sweep, "E_t_over_nE1")   # the values Fig. 5 draws
    for n_grains in sweep["N"].values:
        lines.append(f"paper's protocol, N = {int(n_grains)}: "
                     + _ratio_stats(ratio.sel(N=n_grains).values.ravel()))
    master = answer.master_equation_per_state(states)
    if master["states"]:
        lines.append(
            f"every state the replicas and sweeps found with n > 0 ({master['states']} state-points): "
            f"E_t / (n E_1) = {number(master['mean'], 4)} +- {number(master['std'], 2)} (s.d.), from "
            f"{number(master['min'], 4)} to {number(master['max'], 4)}; "
            f"{100 * master['within_tolerance']:.0f} % within {100 * master['tolerance']:g} % of 1")
    if occ is not None and "n_resonant" in sweep:
        n_paper = final_state_view(sweep, "n_resonant")
        for n_grains in sweep["N"].values:
            pairs = []
            for gamma in n_paper["Gamma"].values:
                p = _occupation_at(occ, int(n_grains), float(gamma))
                n = n_paper.sel(Gamma=gamma, N=n_grains).values.ravel()[0]
                if p is not None and np.isfinite(n):
                    pairs.append((float(gamma), int(n), p))
            if pairs:
                lines.append(f"each point is one run of {PAPER_RUN_PERIODS} periods (the paper's protocol); "
                             f"N = {int(n_grains)}: " + paper_against_occupation(pairs, int(n_grains)))
    return "The master equation against the measured energies:\n\n" + bullets(lines)


def _states_lines(states: xr.Dataset, over: str) -> list[str]:
    lines = []
    n_of = states["attractor_n_resonant"].values
    for value in states[over].values:
        one = states.sel({over: value})
        found = np.nan_to_num(one["attractor_found"].values).astype(bool)   # (..., attractor)
        points = int(np.isfinite(one["replicas"].values).sum())
        several = int((np.nan_to_num(one["states_found"].values) > 1).sum())
        modes = sorted({int(n_of[k]) for k in np.flatnonzero(found.reshape(-1, found.shape[-1]).any(axis=0))})
        unresolved = np.nanmean(one["unresolved_fraction"].values)
        lines.append(f"{over} = {value:g}: {plural(points, 'point')}; n found: "
                     f"{', '.join(mode_name(n) for n in modes) or 'none'}; two or more states at "
                     f"{plural(several, 'point')}; {100 * unresolved:.0f} % of the starts unresolved")
    return lines


def phase_diagram_numbers(states: xr.Dataset, over: str) -> str:
    replicas = int(np.nanmax(states["replicas"].values))
    return f"From {plural(replicas, 'start')} a point:\n\n" + bullets(_states_lines(states, over))


def fig8_numbers(ladder: xr.Dataset) -> str:
    lines = []
    for s in ladder["steady_setting"].values:
        one = ladder.sel(steady_setting=s)
        setting = (f"Verlet dt = {number(one['steady_dt'])} s" if str(one["steady_integrator"].values) == "verlet"
                   else f"event, {int(one['steady_contact_steps'])} steps")
        lines.append(
            f"{setting}: E_t error {number(one['steady_energy_error'], 2)} "
            f"[{number(one['steady_energy_error_low'], 2)}, {number(one['steady_energy_error_high'], 2)}], "
            f"phase error {number(one['steady_phase_error'], 2)}, state-fraction distance "
            f"{number(one['steady_fraction_distance'], 2)} (unresolvable below "
            f"{number(one['steady_fraction_distance_null'], 2)}), {plural(one['steady_replicas'], 'start')}, "
            f"{number(one['steady_wall_clock'], 2)} s a run")
    worst = ladder["collision_duration_error"].max("collision_case")
    for s in ladder["collision_setting"].values:
        one = ladder.sel(collision_setting=s)
        setting = (f"Verlet dt = {number(one['collision_dt'])} s"
                   if str(one["collision_integrator"].values) == "verlet"
                   else f"event, {int(one['collision_contact_steps'])} steps")
        lines.append(f"single collision, {setting}: worst duration error {number(worst.sel(collision_setting=s), 2)}")
    return (f"Steady state at Gamma = {ladder.attrs['Gamma']:g}, N = {ladder.attrs['N']}, against "
            f"{ladder.attrs['reference_contact_steps']} event steps (95 % bootstrap intervals):\n\n" + bullets(lines))


def _interval(value: float, low: float, high: float, digits: int = 2) -> str:
    return f"{number(value, digits)} [{number(low, digits)}, {number(high, digits)}]"


def _at_points(occ: xr.Dataset):
    """(N, [(Gamma, the point's Dataset)]) for every N of an occupation Dataset at its first (phi, f)."""
    phi, f = float(occ["phi"].values[0]), float(occ["f"].values[0])
    for n_grains in occ["N"].values:
        one = occ.sel(phi=phi, f=f, N=n_grains)
        points = [(float(g), one.sel(Gamma=g)) for g in one["Gamma"].values if np.isfinite(one["runs"].sel(Gamma=g))]
        yield int(n_grains), points


def _onsets(occ: xr.Dataset, n_grains: int) -> list[str]:
    """Each level's onset Gamma with its interval, or 'below the grid'."""
    values = [occ[v].sel(N=n_grains).values.ravel()[: n_grains + 1]
              for v in ("onset_Gamma", "onset_Gamma_low", "onset_Gamma_high")]
    return [f"{mode_name(n)} at {_interval(o, lo, hi, 3)}" if np.isfinite(o) else f"{mode_name(n)} below the grid"
            for n, (o, lo, hi) in enumerate(zip(*values)) if not np.isnan(o)]


def _top_shares(p: xr.Dataset, n_grains: int) -> str:
    """The two most occupied levels of a point with their intervals [%]."""
    share = p["occupation"].values[: n_grains + 1]
    low, high = p["occupation_low"].values, p["occupation_high"].values
    top = [int(k) for k in np.argsort(-np.nan_to_num(share))[:2] if share[k] > 0]
    return ", ".join(f"{mode_name(k)} {_interval(100 * share[k], 100 * low[k], 100 * high[k], 3)} %" for k in top)


def _mean_level(p: xr.Dataset) -> str:
    """A point's mean level with its interval, where the dataset has one."""
    if "mean_level_low" not in p:
        return number(float(p["mean_level"]), 3)
    return _interval(float(p["mean_level"]), float(p["mean_level_low"]), float(p["mean_level_high"]), 3)


def fig10_numbers(occ: xr.Dataset) -> str:
    """Per N: each Gamma's mean level and its two most occupied levels with 95 % intervals,
    the onsets, and the runs behind them (granpipe.analysis.occupation)."""
    lines = []
    for n_grains, points in _at_points(occ):
        parts = [f"Gamma {gamma:g}: mean n {_mean_level(p)}; {_top_shares(p, n_grains)}"
                 for gamma, p in points]
        paper = [(gamma, int(p["paper_protocol_level"]), p) for gamma, p in points
                 if np.isfinite(float(p["paper_protocol_level"]))]
        runs = int(np.nanmax([float(p["runs"]) for _, p in points])) if points else 0
        periods = int(np.nanmax([float(p["run_periods"]) for _, p in points])) if points else 0
        lines.append(f"N = {n_grains} ({plural(runs, 'run')} of {periods} periods a point): " + "; ".join(parts)
                     + ". Onsets (occupation above the level below's, 95 % bootstrap): "
                     + (", ".join(_onsets(occ, n_grains)) or "none")
                     + f". The paper's protocol (run 0 at period {PAPER_RUN_PERIODS}): "
                     + paper_against_occupation(paper, n_grains))
    return ("Time in each level (% of the analysed time, 95 % block-bootstrap intervals), "
            "granpipe.analysis.occupation:\n\n" + bullets(lines))


def switch_rate_upper(p: xr.Dataset) -> float:
    """One-sided 95 % upper bound on a point's switches per 1000 periods (Poisson on the count)."""
    from granpipe.analysis.occupation import gamma_quantile

    periods = float(p["analysed_periods"])
    if not periods > 0:
        return math.nan
    return 1000.0 * gamma_quantile(int(p["switches"]) + 1, 0.95) / periods


def _time_scale(points: Sequence[tuple[float, xr.Dataset]], rates: Sequence[float]) -> str:
    """Whether a chain's states are effectively attractors on the paper's time scale
    (:data:`ATTRACTOR_MAX_SWITCHES_PER_1000`, judged on each point's 95 % upper bound of
    the rate, so that runs too short to see a switch prove nothing), and what a run of the
    paper's length sees."""
    finite = [(g, r, p) for (g, p), r in zip(points, rates) if np.isfinite(r)]
    if not finite:
        return "no switch rate measured"
    gamma, worst, _ = max(finite, key=lambda t: t[1])
    seen = (f"a run of the paper's {PAPER_RUN_PERIODS} periods expects "
            f"{number(worst * PAPER_RUN_PERIODS / 1000, 2)} switches at most (Gamma {gamma:g})")
    if worst > ATTRACTOR_MAX_SWITCHES_PER_1000:
        return f"metastable: {seen}, so its state at period {PAPER_RUN_PERIODS} is a snapshot of the hopping"
    upper = max(switch_rate_upper(p) for _, _, p in finite)
    if upper <= ATTRACTOR_MAX_SWITCHES_PER_1000:
        return f"effectively attractors: {seen} (95 % bound {number(upper, 2)})"
    return (f"too few periods to tell attractors from metastable states: {seen}, but the 95 % bound on "
            f"the rate reaches {number(upper, 2)} per 1000 periods")


def fig11_numbers(occ: xr.Dataset) -> str:
    """Per N: the residence times' range, the switch rates, and the points where no run switched
    with the lifetime bound that gives."""
    lines = []
    for n_grains, points in _at_points(occ):
        taus = [float(t) for _, p in points for t in p["residence_time"].values[: n_grains + 1] if np.isfinite(t)]
        rates = [float(p["switch_rate"]) for _, p in points]
        quiet = [(g, float(np.nanmax(np.where(np.nan_to_num(p["time_in_level"].values) > 0,
                                               p["residence_time_lower_bound"].values, np.nan))))
                 for g, p in points if bool(p["no_switch"])]
        text = (f"N = {n_grains}: residence {number(min(taus), 2)} to {number(max(taus), 2)} periods"
                if taus else f"N = {n_grains}: no residence ended within a run")
        text += (f"; {number(min(rates), 2)} to {number(max(rates), 2)} switches per 1000 periods" if rates else "")
        text += "; " + _time_scale(points, rates)
        text += ("; no switch at Gamma " + ", ".join(f"{g:g} (lifetime > {number(b, 2)} periods, 95 %)"
                                                     for g, b in quiet) if quiet else "; a switch at every point")
        lines.append(text)
    dwell = occ.attrs.get("continuation_dwell_periods")
    # a paragraph of its own: text right after a bullet list breaks the rst
    tail = f"\nThe continuation step is {number(float(dwell), 3)} periods." if dwell is not None else ""
    return ("Mean residence times (exponential fit with censoring, exact 95 % intervals):\n\n"
            + bullets(lines) + tail + "\n")


def _ranges(runs: Sequence[Mapping]) -> str:
    return ", ".join(f"{mode_name(r['n'])} ({r['Gamma_from']:g}-{r['Gamma_to']:g})" for r in runs) or "none resolved"


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    """The smallest value at which the weights' cumulative share reaches one half."""
    order = np.argsort(values)
    share = np.cumsum(weights[order]) / weights.sum()
    return float(values[order][np.searchsorted(share, 0.5)])


def _dwell_line(occ: xr.Dataset, n_grains: int) -> str:
    """The continuation step against the long runs' residence times at this N."""
    dwell = occ.attrs.get("continuation_dwell_periods")
    if dwell is None or n_grains not in occ["N"].values:
        return ""
    one = occ.sel(N=n_grains).isel(phi=0, f=0)
    tau = one["residence_time"].values
    weight = np.nan_to_num(one["time_in_level"].values)
    finite = np.isfinite(tau) & (weight > 0)
    if not finite.any():
        bound = float(np.nanmax(np.where(weight > 0, one["residence_time_lower_bound"].values, np.nan)))
        return (f"; a step of {number(float(dwell), 3)} periods against lifetimes over "
                f"{number(bound, 2)} periods (no run switched): the loop is the states' own")
    median = weighted_median(tau[finite], weight[finite])
    return (f"; a step of {number(float(dwell), 3)} periods against a time-weighted median residence of "
            f"{number(median, 2)} periods in the long runs, so each step holds a Gamma for "
            f"{number(float(dwell) / median, 2)} of a lifetime")


def _starts_line(states: xr.Dataset, occ: xr.Dataset, n_grains: int) -> str:
    """How far the starts' levels lie from the long runs' occupation, against noise."""
    far = starts_against_occupation(states, occ, n_grains)
    if not far["Gamma"].size:
        return ""
    worst = int(np.argmax(far["distance"]))
    return (f"; the starts' levels against the long runs' occupation: a total-variation distance of "
            f"{number(float(far['distance'].mean()), 2)} on average over {plural(far['Gamma'].size, 'Gamma')} "
            f"(as many draws from the occupation itself: {number(float(far['noise'].mean()), 2)}), "
            f"the largest {number(float(far['distance'][worst]), 2)} at Gamma {far['Gamma'][worst]:g}")


def fig9_numbers(states: xr.Dataset, occ: xr.Dataset | None = None) -> str:
    result = answer.answer(states)
    lines = []
    for n_grains, one in result["per_N"].items():
        coexist = "; ".join(
            f"Gamma {c['Gamma_from']:g}-{c['Gamma_to']:g}: "
            + ", ".join(f"{label} {100 * share:.0f} %" for label, share in c["states"].items())
            for c in one["coexistence"]) or "nowhere"
        mode_one = one["mode_one"]["found_at_Gamma"]
        by_replicas = ", ".join(f"{g:g}" for g in one["mode_one"]["by_replicas_at_Gamma"]) or "none"
        minority = ", ".join(f"{m['Gamma']:g} (n = {m['n']}, {100 * m['fraction']:.0f} %)"
                             for m in one["paper_minority"]) or "nowhere"
        lines.append(
            f"N = {n_grains}: up sweep {_ranges(one['up_sweep'])}; down sweep {_ranges(one['down_sweep'])}; "
            f"two or more states at {coexist}; mode I "
            f"{'found at Gamma ' + ', '.join(f'{g:g}' for g in mode_one) if mode_one else 'never found'}"
            f"{f' (by replicas: {by_replicas})' if mode_one else ''}; "
            f"the paper's start lands in a minority state at Gamma {minority}"
            + (_dwell_line(occ, int(n_grains)) + _starts_line(states, occ, int(n_grains)) if occ is not None else ""))
    read = "" if result["read_at_period"] is None else f", each read at period {result['read_at_period']}"
    return (f"The sweeps and the replicas ({plural(result['replicas'], 'start')} a point{read}; phi = {result['phi']:g}, "
            f"f = {result['f']:g} Hz), granpipe.analysis.answer:\n\n" + bullets(lines))


def state_clip_numbers(summary: xr.Dataset, periods: Sequence[float]) -> str:
    return (f"Periods {periods[0]:g} to {periods[1]:g} of the paper's protocol at "
            f"{state_line(summary)}.\n")


def switch_clip_numbers(choice: Mapping, comparison: Mapping, window: Sequence[float]) -> str:
    what = {"switch": "the first switch between steady states",
            "transient end": "no run of the study switches: the end of its longest start-up transient",
            "no switch": "no run of the study switches or has a start-up transient in its recorded periods: "
                         "the first of them"}[choice["kind"]]
    same = ("the same impact counts in every period of the clip" if comparison["clip_impact_counts_equal"]
            else "impact counts that differ from the original's in the clip")
    change = (f"{choice['to_state']} from period {choice['period']}" if choice["kind"] == "no switch"
              else f"{choice['from_state']} -> {choice['to_state']} at period {choice['period']}")
    if comparison.get("first_differing_period", -1) is None:
        replay = ("bit-identical to the original in every per-period variable: watching a run never changes "
                  "it (granpipe.clips)")
    else:
        replay = (f"bit-identical to the original in every per-period variable before period "
                  f"{comparison['identical_before']}, then within a relative "
                  f"{number(comparison['clip_energy_max_relative_deviation'], 2)} in the energies, with {same}; "
                  f"a watched run should be the run itself, so this is a bug to report (granpipe.clips)")
    return (f"{what}: {change} of ``{choice['run']}``; the clip shows periods {window[0]:g} to "
            f"{window[1]:g}. The run was simulated again with a trajectory window: {replay}.\n")


def fig6_numbers(states: xr.Dataset) -> str:
    return phase_diagram_numbers(states, "phi")


def fig7_numbers(states: xr.Dataset, occ: xr.Dataset | None = None) -> str:
    """The replicas' points and modes per frequency; with the long runs on the same grid
    (the ``fig7_occupation`` study), what their most occupied levels say beside them."""
    text = phase_diagram_numbers(states, "f")
    if occ is None:
        return text
    # a paragraph of its own: text right after a bullet list breaks the rst
    return (text + "\nThe long runs beside them (granpipe.analysis.occupation; shares of the time in a "
            "level, unresolved time left out):\n\n" + bullets(long_run_lines(states, occ)))


def long_run_lines(states: xr.Dataset, occ: xr.Dataset) -> list[str]:
    """Per frequency: how much of the time the most occupied level holds, where it holds
    under half, where its mode is not the replicas' most probable one, and the switches."""
    lines = []
    phi = float(occ["phi"].values[0])
    for f in occ["f"].values:
        one = occ.sel(phi=phi, f=f).transpose("N", "Gamma", ...)
        share = one["occupation"].values
        resolved = np.nansum(share, axis=-1)
        have = np.isfinite(one["runs"].values) & (resolved > 0)
        if not have.any():
            continue
        share = share / np.where(have, resolved, 1.0)[..., None]
        top = np.argmax(np.nan_to_num(share, nan=-1.0), axis=-1)
        top_share = np.take_along_axis(share, top[..., None], axis=-1)[..., 0]
        sizes, gammas = one["N"].values.astype(int), one["Gamma"].values
        cells = list(zip(*np.nonzero(have)))
        least = min(cells, key=lambda c: top_share[c])
        text = (f"f = {float(f):g} Hz, {plural(len(cells), 'point')}, "
                f"{plural(int(np.nanmax(one['runs'].values)), 'run')} of "
                f"{int(np.nanmax(one['run_periods'].values))} periods a point: the most occupied level holds "
                f"{100 * float(np.median(top_share[have])):.0f} % of the time at the median point, under half "
                f"at {plural(int((top_share[have] < 0.5).sum()), 'point')} (least: N = {sizes[least[0]]}, "
                f"Gamma {gammas[least[1]]:g}, n = {top[least]} with {100 * top_share[least]:.0f} %)")
        if phi in states["phi"].values and f in states["f"].values:
            replicas = mode_probabilities(states).sel(phi=phi, f=f).reindex(N=sizes, Gamma=gammas)
            replicas = replicas.transpose("N", "Gamma", "mode").values
            compared = [c for c in cells if np.isfinite(replicas[c]).all()]
            differ = sum(MODES.index(mode_of(int(top[c]), int(sizes[c[0]]))) != int(np.argmax(replicas[c]))
                         for c in compared)
            text += (f"; its mode is not the replicas' most probable one at {differ} of "
                     f"{plural(len(compared), 'point')}")
        rate = np.where(have, one["switch_rate"].values, np.nan)
        fastest = np.unravel_index(np.nanargmax(rate), rate.shape)
        quiet = int(np.nansum(np.where(have, one["no_switch"].values, 0.0)))
        text += (f"; up to {number(rate[fastest], 2)} switches per 1000 periods (N = {sizes[fastest[0]]}, "
                 f"Gamma {gammas[fastest[1]]:g}); no switch at {plural(quiet, 'point')}")
        lines.append(text)
    return lines


FIGURE_NUMBERS: dict[str, Callable[..., str]] = {
    figure: globals()[figure.split("_", 1)[0] + "_numbers"] for figure in FIGURES}
"""Each figure of granpipe.workflow.figures (``figN_<topic>``) -> its numbers, ``figN_numbers``: a
function of the datasets that the table names for its caption, in that order."""


def clip_page(gif: str | Path, title: str, text: str) -> str:
    """A self-contained HTML page showing the GIF at ``gif``, with a title and a caption."""
    data = base64.b64encode(Path(gif).read_bytes()).decode("ascii")
    return (f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title></head>\n'
            f'<body style="font-family: sans-serif; margin: 1em">\n<h3>{html.escape(title)}</h3>\n'
            f'<img alt="{html.escape(title)}" style="max-width: 100%" src="data:image/gif;base64,{data}">\n'
            f"<p>{html.escape(text)}</p>\n</body></html>\n")
