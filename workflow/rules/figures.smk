# Stage 5: one rule for every figure of granpipe.workflow.figures, and one
# script (workflow/scripts/<figure>.py) and granpipe.figures module per figure.
# A figure reads datasets on disk only, so restyling it (its module, its
# script, its options, matplotlibrc) reruns that figure and nothing upstream:
# each job's params hold its own figure's sources and options only, and
# Snakemake compares a job's script with its own outputs.


rule figure:
    input:
        unpack(figure_inputs),
        style="matplotlibrc",
        caption="results/captions/{figure}.rst",
    output:
        pdf="results/figures/{figure}.pdf",
        png=report(
            "results/figures/{figure}.png",
            caption="../report/figure.rst",
            category="Figures",
        ),
    log:
        "results/logs/figures/{figure}.log",
    benchmark:
        "results/benchmarks/figures/{figure}.tsv"
    wildcard_constraints:
        figure="|".join(FIGURES),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        runs=lambda wildcards: PLAN.figure_runs(wildcards.figure, "runs"),
        summaries=lambda wildcards: PLAN.figure_runs(wildcards.figure, "summaries"),
        options=lambda wildcards: config["figures"][wildcards.figure],
        sources=lambda wildcards: FIGURE_SOURCES[wildcards.figure],
    script:
        "../scripts/{wildcards.figure}.py"
