# Stages 2-4: summarize each run (steady state, modes, phases, energies),
# aggregate the summaries of each study into a sweep, fit Fig. 3's lines.


rule summarize:
    input:
        checked(lambda wildcards: f"results/runs/{wildcards.scan}/{wildcards.bin}"),
    output:
        directory("results/summaries/{scan}/{bin}"),
    log:
        "results/logs/summarize/{scan}/{bin}.log",
    benchmark:
        "results/benchmarks/summarize/{scan}/{bin}.tsv"
    wildcard_constraints:
        scan=r"f[^/_]+_N\d+_phi[^/_]+",
        bin=r"b\d+",
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("summarize")["runtime"],
        mem_mb=rule_resources("summarize")["mem_mb"],
    params:
        window=config["analysis"]["window"],
        energy_window=config["analysis"]["energy_window"],
        sources=SOURCES["analysis"],
    script:
        "../scripts/summarize.py"


rule aggregate:
    input:
        checked(lambda wildcards: study_batches("summaries", wildcards.study)),
    output:
        "results/sweeps/{study}.nc",
    log:
        "results/logs/aggregate/{study}.log",
    benchmark:
        "results/benchmarks/aggregate/{study}.tsv"
    wildcard_constraints:
        study="|".join(SWEEP_STUDIES),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("aggregate")["runtime"],
        mem_mb=rule_resources("aggregate")["mem_mb"],
    params:
        summaries=lambda wildcards: study_files("summaries", wildcards.study),
        sources=SOURCES["analysis"],
    script:
        "../scripts/aggregate.py"


rule fit_phase:
    input:
        checked("results/sweeps/fig3_phase.nc"),
    output:
        "results/sweeps/fig3_phase_fit.nc",
    log:
        "results/logs/fit_phase.log",
    benchmark:
        "results/benchmarks/fit_phase.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("aggregate")["runtime"],
        mem_mb=rule_resources("aggregate")["mem_mb"],
    params:
        sources=SOURCES["analysis"],
    script:
        "../scripts/fit_phase.py"
