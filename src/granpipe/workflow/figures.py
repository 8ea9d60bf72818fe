"""The figures, and what each one is drawn from and its caption quotes.

One table for the workflow's one figure rule and the caption rule
(workflow/rules/figures.smk, report.smk), rule all's targets
(:meth:`granpipe.workflow.plan.Plan.targets`) and granpipe.report's caption
numbers. A figure's other pieces go by its name, ``figN_<topic>``:

====================================  ========================================
granpipe/figures/<figure>.py          ``plot``: datasets in, a Figure out
workflow/scripts/<figure>.py          the figure job's script
workflow/report/<figure>.rst          the caption's text
granpipe.report ``figN_numbers``      the caption's numbers
config ``figures.<figure>``           the options of ``plot``
results/figures/<figure>.pdf, .png    the figure
====================================  ========================================

A figure reads datasets whole (named inputs of its job) and, for Figs. 2 and
4, the runs of its own study (the study of the figure's name) one by one
from their batch files. A caption quotes datasets, or its study's runs of
one stage, named by the stage (``summaries``). A figure may also read a
study that only some configs have, read as levels (``occupation: true``,
results/sweeps/<study>.nc): Fig. 7 draws the long runs of
config/fig7_long.yaml's ``fig7_occupation`` beside its replicas when the
config has that study, and its caption quotes them; without it, Fig. 7 is its
replicas alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping


@dataclass(frozen=True)
class Figure:
    datasets: Mapping[str, str] = field(default_factory=dict)
    """Input name (as the figure's script reads it) -> a dataset file under results/."""
    run_stages: tuple[str, ...] = ()
    """The stages (``runs``, ``summaries``) of its study that it reads run by run."""
    caption: tuple[str, ...] = ()
    """What the caption's numbers take, in order: dataset files, or a stage of its study's runs."""
    occupation: Mapping[str, str] = field(default_factory=dict)
    """Input name -> a study read as levels whose dataset (results/sweeps/<study>.nc) the figure
    draws, and its caption's numbers take after the others, where the config has that study."""


FIGURES: dict[str, Figure] = {
    "fig2_positions": Figure(run_stages=("runs", "summaries"), caption=("summaries",)),
    "fig3_phase": Figure({"sweep": "results/sweeps/fig3_phase.nc", "fit": "results/sweeps/fig3_phase_fit.nc"},
                         caption=("results/sweeps/fig3_phase_fit.nc",)),
    "fig4_collisions": Figure(run_stages=("runs",), caption=("summaries",)),
    "fig5_energy": Figure({"sweep": "results/sweeps/fig5_energy.nc", "states": "results/sweeps/coexistence_states.nc"},
                          caption=("results/sweeps/fig5_energy.nc", "results/sweeps/coexistence_states.nc",
                                   "results/sweeps/occupation.nc")),
    "fig6_phase_diagram_phi": Figure({"states": "results/sweeps/fig6_phase_diagram_phi_states.nc"},
                                     caption=("results/sweeps/fig6_phase_diagram_phi_states.nc",)),
    "fig7_phase_diagram_N": Figure({"states": "results/sweeps/fig7_phase_diagram_N_states.nc"},
                                   caption=("results/sweeps/fig7_phase_diagram_N_states.nc",),
                                   occupation={"occupation": "fig7_occupation"}),
    "fig8_accuracy_cost": Figure({"ladder": "results/accuracy/fig8_accuracy_cost.nc"},
                                 caption=("results/accuracy/fig8_accuracy_cost.nc",)),
    "fig9_hysteresis": Figure({"states": "results/sweeps/coexistence_states.nc"},
                              caption=("results/sweeps/coexistence_states.nc", "results/sweeps/occupation.nc")),
    "fig10_occupation": Figure({"occupation": "results/sweeps/occupation.nc"},
                               caption=("results/sweeps/occupation.nc",)),
    "fig11_residence": Figure({"occupation": "results/sweeps/occupation.nc"},
                              caption=("results/sweeps/occupation.nc",)),
}
"""Figure name -> what it reads, in the report's order."""

