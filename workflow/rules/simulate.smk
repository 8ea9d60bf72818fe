# Stage 1: simulate each batch of points; one netCDF per point.


rule simulate:
    output:
        directory("results/runs/{scan}/{bin}"),
    log:
        "results/logs/simulate/{scan}/{bin}.log",
    benchmark:
        "results/benchmarks/simulate/{scan}/{bin}.tsv"
    wildcard_constraints:
        scan=r"f[^/_]+_N\d+_phi[^/_]+",
        bin=r"b\d+",
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=simulate_runtime,
        mem_mb=rule_resources("simulate")["mem_mb"],
    params:
        scenes=batch_scenes,
        sources=SOURCES["simulation"],
    script:
        "../scripts/simulate.py"
