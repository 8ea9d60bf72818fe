# Stage 1: simulate each batch of runs and summarise each run (steady state,
# modes, phases, energies) in the same job, from the runs in memory: one file
# of runs and one of summaries per batch (granpipe.batchfile). The outputs are
# update() files: a job finds its batch's previous runs there (and a killed
# job's in its checkpoint folder) and simulates only the runs it lacks. A scan
# that only studies reading their runs alone hold (the occupation study's long
# runs) is simulated by simulate_runs, without summaries.


rule simulate:
    input:
        checked_outputs(
            "results/runs/{scan}/{bin}.nc", "results/summaries/{scan}/{bin}.nc"
        ),
    output:
        runs=update("results/runs/{scan}/{bin}.nc"),
        summaries=update("results/summaries/{scan}/{bin}.nc"),
    log:
        "results/logs/simulate/{scan}/{bin}.log",
    benchmark:
        "results/benchmarks/simulate/{scan}/{bin}.tsv"
    wildcard_constraints:
        scan=SUMMARISED_SCANS,
        bin=r"b\d+",
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=simulate_runtime,
        mem_mb=rule_resources("simulate")["mem_mb"],
    params:
        runs=batch_runs,
        replicas=config["replicas"],
        analysis=lambda wildcards: PLAN.scan_analysis(wildcards.scan),
        sources=SOURCES,
        checkpoints=lambda wildcards: checkpoint_folder(
            f"results/runs/{wildcards.scan}/{wildcards.bin}.nc"
        ),
    script:
        "../scripts/simulate.py"


rule simulate_runs:
    input:
        checked_outputs("results/runs/{scan}/{bin}.nc"),
    output:
        runs=update("results/runs/{scan}/{bin}.nc"),
    log:
        "results/logs/simulate/{scan}/{bin}.log",
    benchmark:
        "results/benchmarks/simulate/{scan}/{bin}.tsv"
    wildcard_constraints:
        scan=UNSUMMARISED_SCANS,
        bin=r"b\d+",
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=simulate_runtime,
        mem_mb=rule_resources("simulate")["mem_mb"],
    params:
        runs=batch_runs,
        replicas=config["replicas"],
        # no analysis: editing it reruns no batch of runs alone
        sources={"simulation": SOURCES["simulation"]},
        checkpoints=lambda wildcards: checkpoint_folder(
            f"results/runs/{wildcards.scan}/{wildcards.bin}.nc"
        ),
    script:
        "../scripts/simulate_runs.py"


# Continuation sweeps: one job per study, scan and direction, its steps in
# order (each continues from the previous one's final state), each Gamma also
# seeded from the states the replicas found at the previous Gamma.
rule continuation:
    input:
        lambda wildcards: sweep_inputs(wildcards),
        checked_outputs(
            "results/continuation/{study}/{scan}/{direction}/runs.nc",
            "results/continuation/{study}/{scan}/{direction}/summaries.nc",
        ),
    output:
        runs=update("results/continuation/{study}/{scan}/{direction}/runs.nc"),
        summaries=update("results/continuation/{study}/{scan}/{direction}/summaries.nc"),
    log:
        "results/logs/continuation/{study}/{scan}/{direction}.log",
    benchmark:
        "results/benchmarks/continuation/{study}/{scan}/{direction}.tsv"
    wildcard_constraints:
        study="|".join(STATES_STUDIES),
        scan=r"f[^/_]+_N\d+_phi[^/_]+(_p\d+t\d+)?",
        direction="|".join(DIRECTIONS),
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=continuation_runtime,
        mem_mb=rule_resources("continuation")["mem_mb"],
    params:
        steps=lambda wildcards: PLAN.sweep_steps(
            wildcards.study, wildcards.scan, wildcards.direction
        ),
        continuation=lambda wildcards: PLAN.continuations[wildcards.study],
        min_state_periods=config["states"]["min_state_periods"],
        sources=SOURCES,
        checkpoints=lambda wildcards: checkpoint_folder(
            f"results/continuation/{wildcards.study}/{wildcards.scan}/{wildcards.direction}"
        ),
    script:
        "../scripts/continuation.py"


# A damaged result's marker (common.smk, rebuild_damaged): made first, an
# input of the job that makes the result, so that job reruns in this run.
localrules:
    mark_damaged,


rule mark_damaged:
    output:
        f"{DAMAGED_MARKERS}{{path}}.{{stamp}}.mark",
    log:
        "results/logs/mark_damaged/{path}.{stamp}.log",
    wildcard_constraints:
        path=r"results/.+\.nc",
        stamp=r"\d+-\d+",
    conda:
        "../envs/granpipe.yaml"
    shell:
        "touch {output} && echo 'damaged: {wildcards.path}' > {log}"
