# Stage 5: one rule, one script and one granpipe.figures module per figure.
# A figure reads datasets on disk only, so restyling it (its module, its
# options, matplotlibrc) reruns that figure and nothing upstream.


rule fig2_positions:
    input:
        runs=checked(study_batches("runs", "fig2_positions")),
        summaries=checked(study_batches("summaries", "fig2_positions")),
        style="matplotlibrc",
        caption="results/captions/fig2_positions.rst",
    output:
        pdf="results/figures/fig2_positions.pdf",
        png=report(
            "results/figures/fig2_positions.png",
            caption="../report/fig2_positions.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig2_positions.log",
    benchmark:
        "results/benchmarks/figures/fig2_positions.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        runs=study_files("runs", "fig2_positions"),
        summaries=study_files("summaries", "fig2_positions"),
        options=config["figures"]["fig2_positions"],
        sources=figure_hash("fig2_positions"),
    script:
        "../scripts/fig2_positions.py"


rule fig3_phase:
    input:
        sweep=checked("results/sweeps/fig3_phase.nc"),
        fit=checked("results/sweeps/fig3_phase_fit.nc"),
        style="matplotlibrc",
        caption="results/captions/fig3_phase.rst",
    output:
        pdf="results/figures/fig3_phase.pdf",
        png=report(
            "results/figures/fig3_phase.png",
            caption="../report/fig3_phase.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig3_phase.log",
    benchmark:
        "results/benchmarks/figures/fig3_phase.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig3_phase"],
        sources=figure_hash("fig3_phase"),
    script:
        "../scripts/fig3_phase.py"


rule fig4_collisions:
    input:
        runs=checked(study_batches("runs", "fig4_collisions")),
        style="matplotlibrc",
        caption="results/captions/fig4_collisions.rst",
    output:
        pdf="results/figures/fig4_collisions.pdf",
        png=report(
            "results/figures/fig4_collisions.png",
            caption="../report/fig4_collisions.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig4_collisions.log",
    benchmark:
        "results/benchmarks/figures/fig4_collisions.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        runs=study_files("runs", "fig4_collisions"),
        options=config["figures"]["fig4_collisions"],
        sources=figure_hash("fig4_collisions"),
    script:
        "../scripts/fig4_collisions.py"


rule fig5_energy:
    input:
        sweep=checked("results/sweeps/fig5_energy.nc"),
        states=checked("results/sweeps/coexistence_states.nc"),
        style="matplotlibrc",
        caption="results/captions/fig5_energy.rst",
    output:
        pdf="results/figures/fig5_energy.pdf",
        png=report(
            "results/figures/fig5_energy.png",
            caption="../report/fig5_energy.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig5_energy.log",
    benchmark:
        "results/benchmarks/figures/fig5_energy.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig5_energy"],
        sources=figure_hash("fig5_energy"),
    script:
        "../scripts/fig5_energy.py"


rule fig6_phase_diagram_phi:
    input:
        states=checked("results/sweeps/fig6_phase_diagram_phi_states.nc"),
        style="matplotlibrc",
        caption="results/captions/fig6_phase_diagram_phi.rst",
    output:
        pdf="results/figures/fig6_phase_diagram_phi.pdf",
        png=report(
            "results/figures/fig6_phase_diagram_phi.png",
            caption="../report/fig6_phase_diagram_phi.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig6_phase_diagram_phi.log",
    benchmark:
        "results/benchmarks/figures/fig6_phase_diagram_phi.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig6_phase_diagram_phi"],
        sources=figure_hash("fig6_phase_diagram_phi"),
    script:
        "../scripts/fig6_phase_diagram_phi.py"


rule fig7_phase_diagram_N:
    input:
        states=checked("results/sweeps/fig7_phase_diagram_N_states.nc"),
        style="matplotlibrc",
        caption="results/captions/fig7_phase_diagram_N.rst",
    output:
        pdf="results/figures/fig7_phase_diagram_N.pdf",
        png=report(
            "results/figures/fig7_phase_diagram_N.png",
            caption="../report/fig7_phase_diagram_N.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig7_phase_diagram_N.log",
    benchmark:
        "results/benchmarks/figures/fig7_phase_diagram_N.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig7_phase_diagram_N"],
        sources=figure_hash("fig7_phase_diagram_N"),
    script:
        "../scripts/fig7_phase_diagram_N.py"


rule fig8_accuracy_cost:
    input:
        ladder=checked("results/accuracy/fig8_accuracy_cost.nc"),
        style="matplotlibrc",
        caption="results/captions/fig8_accuracy_cost.rst",
    output:
        pdf="results/figures/fig8_accuracy_cost.pdf",
        png=report(
            "results/figures/fig8_accuracy_cost.png",
            caption="../report/fig8_accuracy_cost.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig8_accuracy_cost.log",
    benchmark:
        "results/benchmarks/figures/fig8_accuracy_cost.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig8_accuracy_cost"],
        sources=figure_hash("fig8_accuracy_cost"),
    script:
        "../scripts/fig8_accuracy_cost.py"


rule fig9_hysteresis:
    input:
        states=checked("results/sweeps/coexistence_states.nc"),
        style="matplotlibrc",
        caption="results/captions/fig9_hysteresis.rst",
    output:
        pdf="results/figures/fig9_hysteresis.pdf",
        png=report(
            "results/figures/fig9_hysteresis.png",
            caption="../report/fig9_hysteresis.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig9_hysteresis.log",
    benchmark:
        "results/benchmarks/figures/fig9_hysteresis.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig9_hysteresis"],
        sources=figure_hash("fig9_hysteresis"),
    script:
        "../scripts/fig9_hysteresis.py"


rule fig10_occupation:
    input:
        occupation=checked("results/sweeps/occupation.nc"),
        style="matplotlibrc",
        caption="results/captions/fig10_occupation.rst",
    output:
        pdf="results/figures/fig10_occupation.pdf",
        png=report(
            "results/figures/fig10_occupation.png",
            caption="../report/fig10_occupation.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig10_occupation.log",
    benchmark:
        "results/benchmarks/figures/fig10_occupation.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig10_occupation"],
        sources=figure_hash("fig10_occupation"),
    script:
        "../scripts/fig10_occupation.py"


rule fig11_residence:
    input:
        occupation=checked("results/sweeps/occupation.nc"),
        style="matplotlibrc",
        caption="results/captions/fig11_residence.rst",
    output:
        pdf="results/figures/fig11_residence.pdf",
        png=report(
            "results/figures/fig11_residence.png",
            caption="../report/fig11_residence.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/fig11_residence.log",
    benchmark:
        "results/benchmarks/figures/fig11_residence.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        options=config["figures"]["fig11_residence"],
        sources=figure_hash("fig11_residence"),
    script:
        "../scripts/fig11_residence.py"
