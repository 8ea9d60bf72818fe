# Stages 2-3: aggregate the summaries of each study into a sweep of the
# paper's protocol (replica 0) and a table of the states that its replicas and
# sweeps found; fit Fig. 3's lines.


rule aggregate:
    input:
        lambda wildcards: study_batches("summaries", wildcards.study),
        checked_outputs("results/sweeps/{study}.nc"),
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


rule aggregate_states:
    input:
        lambda wildcards: state_inputs(wildcards.study),
        checked_outputs("results/sweeps/{study}_states.nc"),
    output:
        "results/sweeps/{study}_states.nc",
    log:
        "results/logs/aggregate_states/{study}.log",
    benchmark:
        "results/benchmarks/aggregate_states/{study}.tsv"
    wildcard_constraints:
        study="|".join(STATES_STUDIES),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("aggregate")["runtime"],
        mem_mb=rule_resources("aggregate")["mem_mb"],
    params:
        summaries=lambda wildcards: PLAN.study_replica_files(
            "summaries", wildcards.study
        ),
        sweeps=lambda wildcards: [
            s.file("summaries") for s in PLAN.study_sweeps(wildcards.study)
        ],
        min_state_periods=config["states"]["min_state_periods"],
        sources=SOURCES["analysis"],
    script:
        "../scripts/aggregate_states.py"


rule fit_phase:
    input:
        "results/sweeps/fig3_phase.nc",
        checked_outputs("results/sweeps/fig3_phase_fit.nc"),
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


# Each study read for occupation (`occupation: true`): its long runs read as
# levels and spans, the time in each level, residence times, switches
# (granpipe.analysis.occupation), in results/sweeps/<study>.nc.
rule aggregate_occupation:
    input:
        lambda wildcards: study_batches("runs", wildcards.study),
        checked_outputs("results/sweeps/{study}.nc"),
    output:
        "results/sweeps/{study}.nc",
    log:
        "results/logs/aggregate_occupation/{study}.log",
    benchmark:
        "results/benchmarks/aggregate_occupation/{study}.tsv"
    wildcard_constraints:
        study="|".join(PLAN.occupation_studies),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("aggregate")["runtime"],
        mem_mb=rule_resources("aggregate")["mem_mb"],
    params:
        runs=lambda wildcards: PLAN.study_replica_files("runs", wildcards.study),
        settings=config["occupation"],
        continuation_dwell_periods=continuation_dwell_periods(),
        sources=SOURCES["analysis"],
    script:
        "../scripts/aggregate_occupation.py"
