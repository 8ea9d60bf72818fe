# Reproduces every figure of the study (SPEC section 4): `snakemake -j2`.
# Stages: simulate -> summarize (steady state, modes, phases, energy) ->
# aggregate per study -> figures; see README.md, "Workflow layout".
# The config is validated in common.smk: the schema (workflow/schemas, unknown
# keys rejected), then granpipe.workflow's checks of ranges, grids and scenes.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/accuracy.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"


if "animations" in config:

    include: "workflow/rules/animate.smk"


# A real run only (never -n, --lint, --report, nor a cluster job's own parse).
onstart:
    remove_killed_writes()


rule all:
    default_target: True
    input:
        PLAN.targets(),
        animation_targets(PLAN, config.get("animations")),
