# Stage 7: animations (granpipe.workflow.animations): a clip of each state of
# Fig. 2's study from its recorded trajectory, and one clip of a state switch,
# re-simulated around the switch (granpipe.clips). Each clip is a GIF and a
# page that shows it in the report. Included where the config has an
# animations section (Snakefile).
from granpipe.workflow.animations import (
    FOLDER as ANIMATIONS,
    SWITCH_CLIP,
    check_animations,
    state_clips,
)

try:
    check_animations(config, PLAN)
except ConfigError as err:
    sys.exit(f"Error in the workflow config: {err}")

STATE_CLIPS = state_clips(PLAN, config["animations"])
CLIP_SOURCES = source_hash("animation.py", "clips.py", "report.py", "run_states.py")


CLIP_OPTIONS = {name: config["animations"][name] for name in ("speed", "fps", "size")}


rule animate_state:
    input:
        lambda wildcards: PLAN.batch_files("runs", [STATE_CLIPS[wildcards.clip]])
        + PLAN.batch_files("summaries", [STATE_CLIPS[wildcards.clip]]),
    output:
        gif=f"{ANIMATIONS}/{{clip}}.gif",
        rst=f"{ANIMATIONS}/{{clip}}.rst",
        html=report(
            f"{ANIMATIONS}/{{clip}}.html",
            caption="../report/animation_state.rst",
            category="Animations",
            subcategory="States of Fig. 2",
        ),
    log:
        f"results/logs/animations/{{clip}}.log",
    benchmark:
        f"results/benchmarks/animations/{{clip}}.tsv"
    wildcard_constraints:
        clip="|".join(STATE_CLIPS) or "no-clips",
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        run=lambda wildcards: PLAN.run_file("runs", STATE_CLIPS[wildcards.clip]),
        summary=lambda wildcards: PLAN.run_file(
            "summaries", STATE_CLIPS[wildcards.clip]
        ),
        periods=config["animations"]["states"]["periods"],
        options=CLIP_OPTIONS,
        sources=CLIP_SOURCES,
    script:
        "../scripts/animate_state.py"


rule animate_switch:
    input:
        PLAN.study_batches("runs", config["animations"]["switch"]["study"])
        + PLAN.study_batches("summaries", config["animations"]["switch"]["study"]),
    output:
        gif=f"{ANIMATIONS}/{SWITCH_CLIP}.gif",
        rst=f"{ANIMATIONS}/{SWITCH_CLIP}.rst",
        choice=f"{ANIMATIONS}/{SWITCH_CLIP}.json",
        html=report(
            f"{ANIMATIONS}/{SWITCH_CLIP}.html",
            caption="../report/animation_switch.rst",
            category="Animations",
            subcategory="A state switch",
        ),
    log:
        f"results/logs/animations/{SWITCH_CLIP}.log",
    benchmark:
        f"results/benchmarks/animations/{SWITCH_CLIP}.tsv"
    conda:
        "../envs/granpipe.yaml"
    threads: 1
    resources:
        runtime=rule_resources("figure")["runtime"],
        mem_mb=rule_resources("figure")["mem_mb"],
    params:
        runs=PLAN.study_replica_files("runs", config["animations"]["switch"]["study"]),
        summaries=PLAN.study_replica_files(
            "summaries", config["animations"]["switch"]["study"]
        ),
        switch=config["animations"]["switch"],
        options=CLIP_OPTIONS,
        sources=CLIP_SOURCES,
        simulation=SOURCES["simulation"],
    script:
        "../scripts/animate_switch.py"
