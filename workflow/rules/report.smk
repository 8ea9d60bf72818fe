# Stage 6: the report's numbers. Each figure's caption (workflow/report)
# includes a fragment of numbers that granpipe.report computes from the
# datasets that granpipe.workflow.figures names for it, so a caption quotes
# only the results.
from granpipe.workflow.animations import targets as animation_targets
from granpipe.workflow.sources import source_hash


rule caption:
    input:
        # a figure's datasets, or the batch files that hold its runs
        lambda wildcards: PLAN.caption_inputs(wildcards.figure),
    output:
        "results/captions/{figure}.rst",
    log:
        "results/logs/captions/{figure}.log",
    benchmark:
        "results/benchmarks/captions/{figure}.tsv"
    wildcard_constraints:
        figure="|".join(FIGURES),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        datasets=lambda wildcards: PLAN.caption_datasets(wildcards.figure),
        sources=source_hash("report.py", "run_states.py", "analysis/answer.py"),
    script:
        "../scripts/caption.py"
