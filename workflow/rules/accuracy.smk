# Fig. 8's data: error against wall-clock cost for each integrator setting.


rule accuracy:
    input:
        checked_outputs("results/accuracy/fig8_accuracy_cost.nc"),
    output:
        "results/accuracy/fig8_accuracy_cost.nc",
    log:
        "results/logs/accuracy.log",
    benchmark:
        "results/benchmarks/accuracy.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("accuracy")["runtime"],
        mem_mb=rule_resources("accuracy")["mem_mb"],
    params:
        options=config["accuracy"],
        sources=SOURCES["accuracy"],
    script:
        "../scripts/accuracy.py"
