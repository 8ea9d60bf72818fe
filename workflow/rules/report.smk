# Stage 6: the report's numbers. Each figure's caption (workflow/report)
# includes a fragment of numbers that granpipe.report computes from the
# datasets the figure is drawn from, so a caption quotes only the results.
from granpipe.workflow.animations import targets as animation_targets
from granpipe.workflow.sources import source_hash

CAPTION_DATA = {
    "fig2_positions": study_files("summaries", "fig2_positions"),
    "fig3_phase": ["results/sweeps/fig3_phase_fit.nc"],
    "fig4_collisions": study_files("summaries", "fig4_collisions"),
    "fig5_energy": [
        "results/sweeps/fig5_energy.nc",
        "results/sweeps/coexistence_states.nc",
        "results/sweeps/occupation.nc",
    ],
    "fig6_phase_diagram_phi": ["results/sweeps/fig6_phase_diagram_phi_states.nc"],
    "fig7_phase_diagram_N": ["results/sweeps/fig7_phase_diagram_N_states.nc"],
    "fig8_accuracy_cost": ["results/accuracy/fig8_accuracy_cost.nc"],
    "fig9_hysteresis": [
        "results/sweeps/coexistence_states.nc",
        "results/sweeps/occupation.nc",
    ],
    "fig10_occupation": ["results/sweeps/occupation.nc"],
    "fig11_residence": ["results/sweeps/occupation.nc"],
}
CAPTION_BATCHES = {
    "fig2_positions": study_batches("summaries", "fig2_positions"),
    "fig4_collisions": study_batches("summaries", "fig4_collisions"),
}


rule caption:
    input:
        # a figure's datasets, or the batch folders that hold them
        checked(
            lambda wildcards: CAPTION_BATCHES.get(
                wildcards.figure, CAPTION_DATA[wildcards.figure]
            )
        ),
    output:
        "results/captions/{figure}.rst",
    log:
        "results/logs/captions/{figure}.log",
    benchmark:
        "results/benchmarks/captions/{figure}.tsv"
    wildcard_constraints:
        figure="|".join(CAPTION_DATA),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        datasets=lambda wildcards: CAPTION_DATA[wildcards.figure],
        sources=source_hash("report.py", "run_states.py", "analysis/answer.py"),
    script:
        "../scripts/caption.py"
