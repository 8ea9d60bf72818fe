# Stage 1: simulate each batch of runs and summarise each run (steady state,
# modes, phases, energies) in the same job: one netCDF per run in each folder.
# Every result goes through the store (granpipe.store), so a batch rerun for
# one changed run recomputes only that run.


rule simulate:
    input:
        checked_outputs("results/runs/{scan}/{bin}", "results/summaries/{scan}/{bin}"),
    output:
        runs=directory("results/runs/{scan}/{bin}"),
        summaries=directory("results/summaries/{scan}/{bin}"),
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
        runs=batch_runs,
        replicas=config["replicas"],
        analysis=config["analysis"],
        sources=SOURCES,
        store=STORE,
    script:
        "../scripts/simulate.py"


# Continuation sweeps: one job per study, scan and direction, its steps in
# order (each continues from the previous one's final state), each Gamma also
# seeded from the states the replicas found at the previous Gamma.
rule continuation:
    input:
        checked(lambda wildcards: sweep_inputs(wildcards)),
        checked_outputs("results/continuation/{study}/{scan}/{direction}"),
    output:
        directory("results/continuation/{study}/{scan}/{direction}"),
    log:
        "results/logs/continuation/{study}/{scan}/{direction}.log",
    benchmark:
        "results/benchmarks/continuation/{study}/{scan}/{direction}.tsv"
    wildcard_constraints:
        study="|".join(STATES_STUDIES),
        scan=r"f[^/_]+_N\d+_phi[^/_]+",
        direction="up|down",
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
        store=STORE,
    script:
        "../scripts/continuation.py"
